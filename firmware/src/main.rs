//! Test firmware for the onboard runtime on a Cortex-M4F (QEMU `mps2-an386`).
//!
//! It embeds a quantized model and golden vectors (both written by `trainer` on the host),
//! validates the blob, runs the complete decision (observation to action) on every vector,
//! checks the decision and a digest of the int8 intermediates bit for bit, measures the stack
//! high-water mark by painting, and exits through semihosting with success or failure.
//!
//! **Panic-freedom proof**: the panic handler calls a function that does not exist. If any
//! panic path survives optimization anywhere in the binary — `onboard` or this harness — the
//! link fails with an undefined reference to `onboard_panic_path_survived`.
#![no_std]
#![no_main]

use core::panic::PanicInfo;
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use onboard::blob::{crc32, QModel, QTrace};
use onboard::channel::Channel;
use onboard::decide::{decide, GREEDY};
use onboard::view::{GtStatus, Neighbor};
use onboard::{LocalView, Params, MAX_HIDDEN, MAX_OBS, MAX_OUT};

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

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn bytes<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.b.get(self.at..self.at.checked_add(N)?)?;
        self.at += N;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Some(a)
    }
    fn u8(&mut self) -> Option<u8> {
        self.bytes::<1>().map(|b| b[0])
    }
    fn u16(&mut self) -> Option<u16> {
        self.bytes::<2>().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Option<u32> {
        self.bytes::<4>().map(u32::from_le_bytes)
    }
    fn f32(&mut self) -> Option<f32> {
        self.bytes::<4>().map(f32::from_le_bytes)
    }
}

fn read_params(r: &mut Reader<'_>) -> Option<Params> {
    let mut f = [0.0f32; 17];
    for v in f.iter_mut() {
        *v = r.f32()?;
    }
    let (q_max_lp, q_max_sp, minislots, n_int) = (r.u16()?, r.u16()?, r.u16()?, r.u16()?);
    let mut intervals = heapless::Vec::new();
    for i in 0..8 {
        let v = r.u16()?;
        if i < n_int {
            intervals.push(v).ok()?;
        }
    }
    Some(Params {
        area_m: f[0],
        v_max_mps: f[1],
        tau_s: f[2],
        d_safe_m: f[3],
        neighbor_radius_m: f[4],
        channel: Channel {
            a_s: f[5],
            b_s: f[6],
            xi_los_db: f[7],
            xi_nlos_db: f[8],
            carrier_hz: f[9],
            height_diff_m: f[10],
            tx_power_w: f[11],
            noise_w: f[12],
        },
        gamma_th: f[13],
        aoi_th_lp_s: f[14],
        aoi_th_sp_s: f[15],
        e_init_j: f[16],
        q_max_lp,
        q_max_sp,
        intervals,
        minislots,
    })
}

fn read_view(r: &mut Reader<'_>, v: &mut LocalView) -> Option<()> {
    v.id = r.u8()?;
    let n_nb = r.u8()?;
    let n_gt = r.u16()?;
    v.x = r.f32()?;
    v.y = r.f32()?;
    v.energy_j = r.f32()?;
    v.neighbors.clear();
    v.gts.clear();
    for _ in 0..n_nb {
        let id = r.u32()? as u8;
        let (x, y) = (r.f32()?, r.f32()?);
        v.neighbors.push(Neighbor { id, x, y }).ok()?;
    }
    for _ in 0..n_gt {
        let g = GtStatus {
            x: r.f32()?,
            y: r.f32()?,
            aoi_lp_s: r.f32()?,
            aoi_sp_s: r.f32()?,
            q_lp: r.u16()?,
            q_sp: r.u16()?,
        };
        v.gts.push(g).ok()?;
    }
    Some(())
}

/// Digest of the int8 intermediates, as `trainer::golden::digest` computes it.
fn digest(
    t: &QTrace,
    d: &onboard::mlp::Dims,
    buf: &mut [u8; MAX_OBS + 2 * MAX_HIDDEN + 4 * MAX_OUT],
) -> u32 {
    let mut n = 0;
    let mut put = |b: u8| {
        if let Some(s) = buf.get_mut(n) {
            *s = b;
            n += 1;
        }
    };
    for &x in t.x.iter().take(d.obs()) {
        put(x as u8);
    }
    for &x in t.h1.iter().take(d.hidden) {
        put(x as u8);
    }
    for &x in t.h2.iter().take(d.hidden) {
        put(x as u8);
    }
    for &a in t.acc3.iter().take(d.out()) {
        for b in a.to_le_bytes() {
            put(b);
        }
    }
    crc32(buf.get(..n).unwrap_or(&[]))
}

static mut VIEW: LocalView = LocalView::new(0, 0.0, 0.0, 0.0);
static mut TRACE: QTrace = QTrace {
    x: [0; MAX_OBS],
    h1: [0; MAX_HIDDEN],
    h2: [0; MAX_HIDDEN],
    acc3: [0; MAX_OUT],
};
static mut DIGEST_BUF: [u8; MAX_OBS + 2 * MAX_HIDDEN + 4 * MAX_OUT] =
    [0; MAX_OBS + 2 * MAX_HIDDEN + 4 * MAX_OUT];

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
fn run(
    view: &mut LocalView,
    trace: &mut QTrace,
    buf: &mut [u8; MAX_OBS + 2 * MAX_HIDDEN + 4 * MAX_OUT],
) -> Option<(u32, u32)> {
    let model = match QModel::new(MODEL) {
        Ok(m) => m,
        Err(_) => {
            out(b"firmware: model blob rejected\n");
            return None;
        }
    };
    let mut r = Reader { b: GOLDEN, at: 0 };
    if r.bytes::<4>()? != *b"GLD1" || r.u16()? != 1 {
        out(b"firmware: golden vectors unreadable\n");
        return None;
    }
    let count = r.u16()?;
    let params = read_params(&mut r)?;
    let dims = model.header().dims();
    let mut failures = 0;
    for _ in 0..count {
        read_view(&mut r, view)?;
        let (gt, mv, interval, _, want_digest) = (r.u16()?, r.u16()?, r.u16()?, r.u16()?, r.u32()?);
        let actor = model.actor(usize::from(view.id));
        let sp = paint_stack();
        bench_marker(1);
        let o = one_decision(&actor, view, &params);
        bench_marker(2);
        let used = stack_used_below(sp);
        if used > DECIDE_STACK.load(Ordering::Relaxed) {
            DECIDE_STACK.store(used, Ordering::Relaxed);
        }
        let ok_decision = match o {
            Ok(d) => {
                usize::from(gt) == d.gt
                    && usize::from(mv) == d.mv
                    && usize::from(interval) == d.interval
            }
            Err(_) => false,
        };
        let mut obs = [0.0f32; MAX_OBS];
        let n = onboard::obs::observe(view, &params, dims.n_uav, &mut obs);
        let mut logits = [0.0f32; MAX_OUT];
        actor.forward_traced(obs.get(..n).unwrap_or(&[]), trace, &mut logits);
        let ok_digest = digest(trace, &dims, buf) == want_digest;
        // Cost of the stages of one decision, each between two markers (3…7).
        bench_marker(3);
        let n = onboard::obs::observe(view, &params, dims.n_uav, &mut obs);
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
    paint_stack();
    // SAFETY: single-threaded, these statics are only used here, once.
    let (view, trace, buf) = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(VIEW),
            &mut *core::ptr::addr_of_mut!(TRACE),
            &mut *core::ptr::addr_of_mut!(DIGEST_BUF),
        )
    };
    let result = run(view, trace, buf);
    out(b"firmware: stack high-water ");
    out_u32(stack_high_water());
    out(b" bytes (whole program); decide() ");
    out_u32(DECIDE_STACK.load(Ordering::Relaxed));
    out(b" bytes below its caller\n");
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
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}
