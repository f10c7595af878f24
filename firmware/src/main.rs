//! Test firmware for the onboard runtime on a Cortex-M4F (QEMU `mps2-an386`).
//!
//! It embeds a quantized model and golden vectors (both written by `trainer` on the host),
//! validates the blob, runs the complete decision (observation to action) on every vector,
//! checks the decision and a digest of the quantized intermediates bit for bit, measures the
//! stack high-water mark by painting, and exits through semihosting with success or failure.
//!
//! With the feature `hil` it is the hardware-in-the-loop firmware instead: it serves the
//! simulator's requests over UART0 (`hil_loop`, protocol `onboard::hil`) for ever.
//!
//! **Panic-freedom proof**: the panic handler calls a function that does not exist. If any
//! panic path survives optimization anywhere in the binary — `onboard` or this harness — the
//! link fails with an undefined reference to `onboard_panic_path_survived`.
#![no_std]
#![no_main]
// The HIL firmware uses none of the golden-vector harness.
#![cfg_attr(feature = "hil", allow(dead_code, unused_imports))]

use core::panic::PanicInfo;
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use onboard::blob::{NetLayout, QModel, QTrace};
use onboard::decide::{decide, GREEDY};
use onboard::golden;
use onboard::{LocalView, Params, MAX_HIDDEN, MAX_OBS, MAX_OUT};

#[cfg(feature = "hil")]
mod hil_loop;
#[cfg(all(feature = "hil", not(feature = "board-f405")))]
mod uart;
#[cfg(all(feature = "hil", feature = "board-f405"))]
mod usart_f405;

static MODEL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/model.q8"));
static GOLDEN: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/golden.gld"));

const PAINT: u32 = 0xA5A5_A5A5;

/// Largest stack depth of one `decide` call, bytes below the caller's stack pointer.
static DECIDE_STACK: AtomicU32 = AtomicU32::new(0);

extern "C" {
    /// Deliberately undefined: referenced only from the panic handler.
    fn onboard_panic_path_survived() -> !;
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    // SAFETY: never executes in a binary that links — the symbol does not exist.
    if cfg!(feature = "find-panics") {
        loop {}
    }
    unsafe { onboard_panic_path_survived() }
}

/// Marks a point for the instruction counter (`../shared/tools/qemu-insncount`).
#[no_mangle]
#[inline(never)]
pub extern "C" fn bench_marker(id: u32) {
    core::hint::black_box(id);
}

fn out(s: &[u8]) {
    if let Ok(mut h) = hio::hstdout() {
        let _ = h.write_all(s);
    }
}

fn out_u32(mut v: u32) {
    let mut buf = [0u8; 10];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 || i == 0 {
            break;
        }
    }
    out(buf.get(i..).unwrap_or(&[]));
}

/// The integration guide's call sequence, the same file the host example compiles (feature
/// `integration-example`; a build of its own, so the measured builds stay as they are).
#[cfg(feature = "integration-example")]
#[path = "../../onboard/examples/flight_controller/slot.rs"]
mod slot;

/// One slot through the integration guide's code (`docs/integration.md`): the mission's
/// parameters, a view built from a vehicle state, the monitor and the network; prints the
/// decision. Returns whether it decided.
#[cfg(feature = "integration-example")]
fn integration_example(view: &mut LocalView) -> bool {
    let (Ok(model), Ok(params)) = (QModel::new(MODEL), slot::mission_params(1000.0)) else {
        return false;
    };
    const K_MAX: usize = 64;
    let k = model.header().dims().n_gt.min(K_MAX);
    let mut gts = [onboard::view::GtStatus {
        x: 0.0,
        y: 0.0,
        aoi_lp_s: 0.0,
        aoi_sp_s: 0.0,
        q_lp: 0,
        q_sp: 0,
    }; K_MAX];
    for (i, g) in gts.iter_mut().enumerate().take(k) {
        g.x = 100.0 + (i % 8) as f32 * 100.0;
        g.y = 100.0 + (i / 8) as f32 * 150.0;
        g.aoi_lp_s = 5.0 * (i % 4) as f32;
        g.q_lp = (i % 2) as u16;
    }
    let own = slot::OwnState {
        id: 0,
        x_m: 750.0,
        y_m: 500.0,
        energy_j: 200e3,
    };
    let reports = [slot::Report {
        id: 1,
        x_m: 250.0,
        y_m: 500.0,
        age_slots: 0,
    }];
    let mut monitor = onboard::monitor::Monitor::new();
    let decided = slot::fill_view(view, &own, &reports, gts.get(..k).unwrap_or(&[]))
        .and_then(|()| slot::decide_slot(&model, view, &params, &mut monitor));
    match decided {
        Ok(d) => {
            out(b"firmware: integration example: GT ");
            out_u32(d.gt as u32);
            out(b", move ");
            out_u32(d.mv as u32);
            out(b", interval index ");
            out_u32(d.interval as u32);
            out(b"\n");
            true
        }
        Err(_) => {
            out(b"firmware: integration example refused its view\n");
            false
        }
    }
}

static mut VIEW: LocalView = LocalView::new(0, 0.0, 0.0, 0.0);
static mut TRACE: QTrace = QTrace {
    x: [0; MAX_OBS],
    h1: [0; MAX_HIDDEN],
    h2: [0; MAX_HIDDEN],
    acc3: [0; MAX_OUT],
};

/// One complete decision, kept out of line so that its whole stack frame lies below the
/// caller's stack pointer (what the stack measurement counts).
#[inline(never)]
fn one_decision(
    actor: &onboard::blob::QActor<'_>,
    view: &LocalView,
    params: &Params,
) -> Result<onboard::Decision, onboard::decide::DecideError> {
    decide(actor, view, params, GREEDY).map(|o| o.decision)
}

/// Runs every golden vector; returns (vectors, failures), or None if the inputs are unusable.
fn run(view: &mut LocalView, trace: &mut QTrace) -> Option<(u32, u32)> {
    let model = match QModel::new(MODEL) {
        Ok(m) => m,
        Err(_) => {
            out(b"firmware: model blob rejected\n");
            return None;
        }
    };
    let mut r = golden::Reader::new(GOLDEN);
    let Some(count) = r.header() else {
        out(b"firmware: golden vectors unreadable\n");
        return None;
    };
    let params = r.params()?;
    let dims = model.header().dims();
    let mut failures = 0;
    for _ in 0..count {
        let want = r.vector(view)?;
        let actor = model.actor(usize::from(view.id));
        let sp = paint_stack();
        bench_marker(1);
        let o = one_decision(&actor, view, &params);
        bench_marker(2);
        let used = stack_used_below(sp);
        if used > DECIDE_STACK.load(Ordering::Relaxed) {
            DECIDE_STACK.store(used, Ordering::Relaxed);
        }
        let ok_decision = o == Ok(want.decision);
        let mut obs = [0.0f32; MAX_OBS];
        let n = onboard::obs::observe(view, &params, dims.layout, dims.n_uav, &mut obs);
        let mut logits = [0.0f32; MAX_OUT];
        let obs_n = obs.get(..n).unwrap_or(&[]);
        let digest = match actor.net() {
            // The MLP's trace lives in a static (3 KiB off the stack).
            NetLayout::Mlp(_) => {
                actor.forward_traced(obs_n, trace, &mut logits);
                golden::trace_digest(trace, &dims)
            }
            // The GT-set pass feeds its digest as it goes: no trace is stored.
            NetLayout::Set(..) => actor.forward_digest(obs_n, &mut logits),
        };
        let ok_digest = digest == want.digest;
        // Cost of the stages of one decision, each between two markers (3…7).
        bench_marker(3);
        let n = onboard::obs::observe(view, &params, dims.layout, dims.n_uav, &mut obs);
        bench_marker(4);
        let masks = onboard::mask::compute(view, &params);
        bench_marker(5);
        let priors = onboard::prior::compute(view, &params, [1.0; 3]);
        bench_marker(6);
        onboard::mlp::Network::forward(&actor, obs.get(..n).unwrap_or(&[]), &mut logits);
        bench_marker(7);
        core::hint::black_box((&masks, &priors, &logits));
        if !(ok_decision && ok_digest) {
            failures += 1;
        }
    }
    Some((u32::from(count), failures))
}

extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
}

/// Fills the free stack below the current stack pointer with a pattern; returns that pointer.
#[inline(always)]
fn paint_stack() -> usize {
    let bottom = core::ptr::addr_of_mut!(__sheap);
    let sp = cortex_m::register::msp::read() as usize;
    let mut p = bottom;
    // SAFETY: [__sheap, sp − 64) is unused stack memory (this program has no heap), and
    // nothing below the stack pointer is live.
    unsafe {
        while (p as usize) < sp - 64 {
            p.write_volatile(PAINT);
            p = p.add(1);
        }
    }
    sp
}

/// Lowest overwritten word from the bottom of the stack region.
fn lowest_touched() -> usize {
    let bottom = core::ptr::addr_of_mut!(__sheap);
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = bottom;
    // SAFETY: reads within RAM between the end of .bss and the stack top.
    unsafe {
        while (p as usize) < top && p.read_volatile() == PAINT {
            p = p.add(1);
        }
    }
    p as usize
}

/// Bytes of stack used below `sp` since it was painted.
fn stack_used_below(sp: usize) -> u32 {
    sp.saturating_sub(lowest_touched()) as u32
}

/// Bytes of stack ever used by the whole program.
fn stack_high_water() -> u32 {
    let top = core::ptr::addr_of!(_stack_start) as usize;
    top.saturating_sub(lowest_touched()) as u32
}

#[entry]
fn main() -> ! {
    // Hardware in the loop: serve the simulator over the board's serial port instead of the
    // golden vectors.
    #[cfg(all(feature = "hil", not(feature = "board-f405")))]
    hil_loop::serve(MODEL, uart::Uart0::init());
    #[cfg(all(feature = "hil", feature = "board-f405"))]
    match usart_f405::Usart1::init() {
        Some(link) => hil_loop::serve(MODEL, link),
        // Never at reset (the peripherals are untaken, the configuration valid): halt.
        None => loop {
            cortex_m::asm::wfi();
        },
    }
    #[cfg(not(feature = "hil"))]
    golden_main()
}

/// The golden-vector check: run every vector, report, exit through semihosting.
#[cfg(not(feature = "hil"))]
fn golden_main() -> ! {
    paint_stack();
    // SAFETY: single-threaded, these statics are only used here, once.
    let (view, trace) = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(VIEW),
            &mut *core::ptr::addr_of_mut!(TRACE),
        )
    };
    let result = run(view, trace);
    out(b"firmware: stack high-water ");
    out_u32(stack_high_water());
    out(b" bytes (whole program); decide() ");
    out_u32(DECIDE_STACK.load(Ordering::Relaxed));
    out(b" bytes below its caller; the view ");
    out_u32(core::mem::size_of::<LocalView>() as u32);
    out(b" bytes\n");
    let ok = match result {
        Some((n, 0)) => {
            out(b"firmware: ");
            out_u32(n);
            out(b"/");
            out_u32(n);
            out(b" golden vectors bit-exact\n");
            n > 0
        }
        Some((n, f)) => {
            out(b"firmware: ");
            out_u32(f);
            out(b" of ");
            out_u32(n);
            out(b" golden vectors FAILED\n");
            false
        }
        None => false,
    };
    #[cfg(feature = "integration-example")]
    let ok = integration_example(view) && ok;
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}
