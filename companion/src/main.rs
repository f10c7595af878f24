//! `companion`: the MAVLink bridge of one UAV's companion computer (crate docs: the
//! conventions). It listens on a UDP port for the autopilots' MAVLink 2 (each autopilot
//! sends to it, as `udpout` / a GCS link), decides each slot when its own vehicle's position
//! for that slot arrives, under the liveness monitor as the shipped runtime flies
//! (`onboard::monitor`: a stall or a lost partner hands the slot to the rule prior), and sends
//! the velocity setpoint to the address its own autopilot sends from, again at `--stream-hz`
//! until the next decision (PX4's offboard mode wants more than 2 Hz), with a heartbeat each
//! second and replies to `TIMESYNC` requests. One JSON line per decision on stdout, written
//! before its setpoint is sent; the counters as one JSON line on stderr at the end.

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use companion::bridge::Swarm;
use companion::frames::{area_from_ned, ned_velocity, Origin};
use companion::mav::{frame, parse, Counters};
use companion::vehicles::{Report, Vehicles};
use mavlink::dialects::common::{
    MavAutopilot, MavFrame, MavMessage, MavModeFlag, MavState, MavType, PositionTargetTypemask,
    HEARTBEAT_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA, TIMESYNC_DATA,
};
use mavlink::MavHeader;
use onboard::blob::QModel;
use onboard::decide::{decide, decide_rule_only, GREEDY};
use onboard::hil::{decode, Request};
use onboard::monitor::{Control, Monitor};
use onboard::view::LocalView;
use std::collections::BTreeMap;
use std::io::Write;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// The MAVLink bridge of a companion computer: positions in, velocity setpoints out.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    scenario: host_sim::cli::ScenarioArgs,
    /// The quantized model (blob, `policy.q8`).
    #[arg(long, value_name = "FILE")]
    model: String,
    /// The mission's data per slot (GTs, energy): views recorded by `host-sim run
    /// --dump-views FILE` (their positions are replaced by the autopilots' reports).
    #[arg(long, value_name = "FILE")]
    views: String,
    /// The UAV this companion decides for.
    #[arg(long, default_value_t = 0)]
    uav: u8,
    /// The MAVLink system id of each UAV, in UAV order (UAV 0 first).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    sysids: Vec<u8>,
    /// The UDP address to listen on.
    #[arg(long, default_value = "127.0.0.1:14560")]
    listen: String,
    /// Decisions without a report after which a partner is lost and leaves the view
    /// (default: the scenario's faults.loss_timeout_slots, the simulator's).
    #[arg(long)]
    loss_slots: Option<u32>,
    /// The liveness monitor (`onboard::monitor`), as the shipped runtime flies: `on` or `off`.
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    monitor: String,
    /// How often the current setpoint is sent again between decisions, Hz (0: once).
    #[arg(long, default_value_t = 4.0)]
    stream_hz: f64,
    /// The origin of GLOBAL_POSITION_INT positions, "LAT,LON" in degrees: the area's
    /// south-west corner (without it, GLOBAL_POSITION_INT is ignored).
    #[arg(long, value_name = "LAT,LON")]
    origin: Option<String>,
    /// Stop after this many decisions (default: when the recorded views end).
    #[arg(long)]
    slots: Option<u32>,
    /// Stop after this long without a datagram, seconds.
    #[arg(long, default_value_t = 10.0)]
    idle_s: f64,
    /// This companion's own MAVLink system id (its heartbeats and setpoints come from it).
    #[arg(long, default_value_t = 200)]
    own_sysid: u8,
}

/// The recorded views by (slot, UAV).
fn read_views(path: &str) -> Result<BTreeMap<(u32, u8), LocalView>> {
    let bytes = std::fs::read(path).with_context(|| format!("--views {path}"))?;
    let mut out = BTreeMap::new();
    for (i, f) in bytes.split(|&b| b == 0).enumerate() {
        if f.is_empty() {
            continue;
        }
        let mut f = f.to_vec();
        match decode::<Request>(&mut f) {
            Ok(Request::Decide { slot, view }) => {
                let id = view.id;
                if out.insert((slot, id), view).is_some() {
                    bail!("--views {path}: slot {slot} of UAV {id} twice (record one episode: --episodes 1)");
                }
            }
            _ => bail!(
                "--views {path}: frame {i} is not a recorded view (host-sim run --dump-views)"
            ),
        }
    }
    Ok(out)
}

fn origin(arg: &Option<String>) -> Result<Option<Origin>> {
    let Some(s) = arg else { return Ok(None) };
    let (lat, lon) = s
        .split_once(',')
        .ok_or_else(|| anyhow!("--origin {s}: LAT,LON in degrees"))?;
    let o = Origin {
        lat_deg: lat
            .trim()
            .parse()
            .with_context(|| format!("--origin {s}"))?,
        lon_deg: lon
            .trim()
            .parse()
            .with_context(|| format!("--origin {s}"))?,
    };
    if !(o.lat_deg.abs() <= 90.0 && o.lon_deg.abs() <= 180.0) {
        bail!("--origin {s}: latitude within ±90°, longitude within ±180°");
    }
    Ok(Some(o))
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}

fn run() -> Result<()> {
    let a = Args::parse();
    let scenario = a.scenario.load().map_err(|e| anyhow!("--scenario: {e}"))?;
    let params = scenario.onboard_params();
    let blob = std::fs::read(&a.model).with_context(|| format!("--model {}", a.model))?;
    let model = QModel::new(&blob).map_err(|e| anyhow!("--model {}: {e:?}", a.model))?;
    let views = read_views(&a.views)?;
    if a.sysids.len() != scenario.num_uavs {
        bail!(
            "--sysids: {} system ids for the scenario's {} UAVs",
            a.sysids.len(),
            scenario.num_uavs
        );
    }
    if usize::from(a.uav) >= a.sysids.len() {
        bail!(
            "--uav {}: the swarm has UAVs 0 to {}",
            a.uav,
            a.sysids.len() - 1
        );
    }
    let mut ids = a.sysids.clone();
    ids.sort_unstable();
    ids.dedup();
    if ids.len() != a.sysids.len() || ids.first() == Some(&0) || ids.contains(&a.own_sysid) {
        bail!(
            "--sysids {:?}: distinct system ids from 1, none the companion's own ({})",
            a.sysids,
            a.own_sysid
        );
    }
    if !(a.stream_hz.is_finite() && a.stream_hz >= 0.0) {
        bail!("--stream-hz {}: a rate ≥ 0", a.stream_hz);
    }
    let origin = origin(&a.origin)?;
    let swarm = Swarm {
        sysids: a.sysids.clone(),
        own: a.uav,
        loss_slots: a
            .loss_slots
            .unwrap_or(u32::try_from(scenario.faults.loss_timeout_slots).unwrap_or(u32::MAX)),
    };
    let mut params = params;
    params.monitor.enabled = a.monitor == "on";
    let partners = u8::try_from(scenario.num_uavs - 1).unwrap_or(u8::MAX);
    let mut monitor = Monitor::expecting(partners);
    let own_sysid = swarm.sysid(a.uav).unwrap_or(0);
    let socket = UdpSocket::bind(&a.listen).with_context(|| format!("--listen {}", a.listen))?;
    socket.set_read_timeout(Some(Duration::from_millis(100)))?;
    let me = MavHeader {
        system_id: u32::from(a.own_sysid),
        component_id: 191, // MAV_COMP_ID_ONBOARD_COMPUTER
        sequence: 0,
    };
    // Slot t starts at (t − 1) τ: a report stamped there is slot t's.
    let slot_ms = (scenario.tau_s * 1000.0).max(1.0);
    let slot_of = |ms: u32| (f64::from(ms) / slot_ms).round() as u32 + 1;
    let resend = (a.stream_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / a.stream_hz));
    let mut current: Option<(SocketAddr, MavMessage)> = None;
    let (mut sent_at, mut beat_at) = (Instant::now(), Instant::now());
    let actor = model.actor(usize::from(a.uav));
    let (mut vehicles, mut counters) = (Vehicles::default(), Counters::default());
    let mut own_addr: Option<SocketAddr> = None;
    let (mut last_slot, mut decisions, mut seq) = (0u32, 0u32, 0u8);
    let mut buf = vec![0u8; 65_536];
    let mut heard = Instant::now();
    let mut out = std::io::stdout().lock();
    let stop = a.slots.unwrap_or(u32::MAX);
    let mut send = |socket: &UdpSocket, to: SocketAddr, msg: &MavMessage| -> Result<()> {
        let h = MavHeader {
            sequence: seq,
            ..me
        };
        seq = seq.wrapping_add(1);
        socket.send_to(&frame(h, msg), to)?;
        Ok(())
    };
    let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        ..Default::default()
    });
    while decisions < stop {
        // The setpoint streamed, a heartbeat each second, between decisions.
        if let Some((to, sp)) = &current {
            if resend.is_some_and(|r| sent_at.elapsed() >= r) {
                send(&socket, *to, sp)?;
                sent_at = Instant::now();
            }
            if beat_at.elapsed() >= Duration::from_secs(1) {
                send(&socket, *to, &heartbeat)?;
                beat_at = Instant::now();
            }
        }
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(r) => r,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                if heard.elapsed().as_secs_f64() > a.idle_s {
                    break;
                }
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        heard = Instant::now();
        for (h, msg) in parse(&buf[..n], &mut counters) {
            let Ok(sysid) = u8::try_from(h.system_id) else {
                counters.unused += 1;
                continue;
            };
            if sysid == own_sysid {
                own_addr = Some(from);
            }
            let report = match &msg {
                MavMessage::LOCAL_POSITION_NED(p) => {
                    let (x, y) = area_from_ned(p.x, p.y);
                    Some((p.time_boot_ms, x, y))
                }
                MavMessage::GLOBAL_POSITION_INT(p) => origin.map(|o| {
                    let (n, e) = o.ned(p.lat, p.lon);
                    let (x, y) = area_from_ned(n, e);
                    (p.time_boot_ms, x, y)
                }),
                MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                    let now = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_nanos() as i64);
                    let reply = MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: now,
                        ts1: t.ts1,
                        ..Default::default()
                    });
                    send(&socket, from, &reply)?;
                    None
                }
                MavMessage::HEARTBEAT(_) => None,
                _ => {
                    counters.unused += 1;
                    None
                }
            };
            let Some((ms, x, y)) = report else { continue };
            if swarm.uav(sysid).is_none() {
                counters.unused += 1;
                continue;
            }
            vehicles.report(
                sysid,
                Report {
                    x,
                    y,
                    time_ms: ms,
                    tick: decisions,
                },
            );
            if sysid != own_sysid {
                continue;
            }
            let slot = slot_of(ms);
            if slot + 10 < last_slot {
                eprintln!("note: the own autopilot's clock went back (a reboot): slots restart");
                last_slot = 0;
            }
            if slot <= last_slot {
                continue;
            }
            // The own vehicle is at a new slot: decide it.
            last_slot = slot;
            let Some(base) = views.get(&(slot, a.uav)) else {
                eprintln!("note: no recorded view for slot {slot}; the run ends");
                return finish(&counters, decisions);
            };
            let view = swarm.view(base, decisions, &vehicles);
            let by_rule = monitor.control_for(&view, &params) == Control::RulePrior;
            let d = if by_rule {
                decide_rule_only(&view, &params).0
            } else {
                decide(&actor, &view, &params, GREEDY)
                    .map_err(|e| anyhow!("slot {slot}: the view does not fit the model: {e:?}"))?
                    .decision
            };
            // The GT the UAV asked for stands for the one it served (the payload link would
            // say; the simulator's conflict rule can give it to another UAV).
            monitor.update(&view, &params, d.gt);
            let (vn, ve) = ned_velocity(d.mv, params.v_max_mps);
            let setpoint =
                MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
                    time_boot_ms: ms,
                    target_system: own_sysid,
                    target_component: 1,
                    coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                    // Velocity only: position, acceleration and yaw ignored.
                    type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                    vx: vn,
                    vy: ve,
                    vz: 0.0,
                    ..Default::default()
                });
            let to = own_addr.unwrap_or(from);
            let neighbors: Vec<_> = view
                .neighbors
                .iter()
                .map(|n| serde_json::json!([n.id, n.x, n.y, n.age_slots]))
                .collect();
            // The line first: whoever reads it after the setpoint finds it complete.
            writeln!(
                out,
                "{}",
                serde_json::json!({
                    "slot": slot, "uav": a.uav, "gt": d.gt, "move": d.mv, "interval": d.interval,
                    "vx_north": vn, "vy_east": ve, "own": [view.x, view.y],
                    "neighbors": neighbors, "rule_prior": by_rule,
                })
            )?;
            out.flush()?;
            send(&socket, to, &setpoint)?;
            send(&socket, to, &heartbeat)?;
            (sent_at, beat_at) = (Instant::now(), Instant::now());
            current = Some((to, setpoint));
            decisions += 1;
        }
    }
    finish(&counters, decisions)
}

fn finish(c: &Counters, decisions: u32) -> Result<()> {
    eprintln!(
        "{}",
        serde_json::json!({
            "decisions": decisions, "datagrams": c.datagrams, "decoded": c.decoded,
            "ignored": c.ignored, "unused": c.unused,
        })
    );
    Ok(())
}
