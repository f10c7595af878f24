//! The integration guide's example on the host (`docs/integration.md`): load and validate a
//! shipped model, build the view from a vehicle's state each slot, decide, fly the move.
//!
//! `cargo run -p onboard --example flight_controller [MODEL.q8]`

mod slot;

use onboard::blob::QModel;
use onboard::monitor::Monitor;
use onboard::moves::next_position;
use onboard::view::GtStatus;
use onboard::LocalView;
use slot::{decide_slot, fill_view, mission_params, OwnState, Report};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../models/paper-k20-a1000/ma-head-net/policy.q8"
        )
        .into()
    });
    let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
    // Validate once (magic, CRC, header, every quantization parameter); then infallible.
    let model = QModel::new(bytes.as_slice()).map_err(|e| format!("{path}: {e}"))?;
    let dims = model.header().dims();
    let params = mission_params(1000.0).map_err(|e| format!("mission parameters: {e}"))?;
    // The GT statuses the uplink reports (here a fixed ring of K terminals, some waiting).
    let gts: Vec<GtStatus> = (0..dims.n_gt)
        .map(|k| {
            let a = k as f32 * core::f32::consts::TAU / dims.n_gt as f32;
            GtStatus {
                x: 500.0 + 350.0 * a.cos(),
                y: 500.0 + 350.0 * a.sin(),
                aoi_lp_s: 5.0 * (k % 4) as f32,
                aoi_sp_s: 0.5 * (k % 3) as f32,
                q_lp: (k % 2) as u16,
                q_sp: (k % 3 == 0) as u16,
            }
        })
        .collect();
    let mut own = OwnState {
        id: 0,
        x_m: 750.0,
        y_m: 500.0,
        energy_j: 200e3,
    };
    let reports = [Report {
        id: 1,
        x_m: 250.0,
        y_m: 500.0,
        age_slots: 0,
    }];
    let mut view = LocalView::new(0, 0.0, 0.0, 0.0);
    let mut monitor = Monitor::new();
    println!(
        "model {path}: U={} K={} hidden={}",
        dims.n_uav, dims.n_gt, dims.hidden
    );
    for t in 1..=5 {
        fill_view(&mut view, &own, &reports, &gts).map_err(|e| format!("slot {t}: {e:?}"))?;
        let d = decide_slot(&model, &view, &params, &mut monitor)
            .map_err(|e| format!("slot {t}: {e:?}"))?;
        let gt = if d.gt < dims.n_gt {
            format!("GT {}", d.gt)
        } else {
            "no GT".into()
        };
        let interval = params.intervals.get(d.interval).copied().unwrap_or(0);
        println!(
            "slot {t}: at ({:.0}, {:.0}) serve {gt}, move {}, check for SPs every {interval} mini-slots",
            own.x_m, own.y_m, d.mv
        );
        // The autopilot flies the move for one slot (V_max τ along the move's direction).
        (own.x_m, own.y_m) = next_position(own.x_m, own.y_m, d.mv, params.v_max_mps, params.tau_s);
        own.energy_j -= 200.0;
    }
    Ok(())
}
