//! The hardware-in-the-loop mode (feature `hil`): announce readiness, then read a request
//! frame from the serial link, act, send one reply frame; for ever. The protocol is
//! `onboard::hil`; every request gets exactly one reply, a frame the firmware cannot act on an
//! error reply, never silence. The link is the board's ([`Link`]): the MPS2 UART0
//! (`uart.rs`) or the STM32F405's USART1 (`usart_f405.rs`).

use cortex_m::peripheral::DWT;
use onboard::blob::QModel;
use onboard::decide::{decide, GREEDY};
use onboard::hil::{
    decode, encode, model_crc, ErrorCode, Reply, Request, MAX_FRAME, PROTOCOL_VERSION,
};
use onboard::Params;

static mut RX: [u8; MAX_FRAME] = [0; MAX_FRAME];
static mut SCRATCH: [u8; MAX_FRAME] = [0; MAX_FRAME];
static mut TX: [u8; MAX_FRAME] = [0; MAX_FRAME];

/// The DWT cycle counter, started, where the core has one (real Cortex-M3/M4/M7). QEMU models
/// no DWT (its control register reads as zero, or as having no cycle counter), so under QEMU
/// the decisions report none and the host says so; `scripts/firmware-check.sh` counts the
/// instructions there instead.
fn cycle_counter() -> Option<cortex_m::peripheral::DWT> {
    let mut p = cortex_m::Peripherals::take()?;
    p.DCB.enable_trace();
    if p.DWT.ctrl.read() == 0 || !cortex_m::peripheral::DWT::has_cycle_counter() {
        return None;
    }
    p.DWT.enable_cycle_counter();
    Some(p.DWT)
}

/// A board's serial link, polled: one byte out, one byte in (waiting for it).
pub trait Link {
    /// Sends one byte, waiting while the transmitter is busy.
    fn put(&mut self, b: u8);
    /// Receives one byte, waiting until one arrives.
    fn get(&mut self) -> u8;
}

/// Reads bytes up to the next 0x00 into `rx`; returns the frame's length, or `None` when it
/// was longer than the buffer (its bytes up to the delimiter are dropped).
fn read_frame(link: &mut impl Link, rx: &mut [u8]) -> Option<usize> {
    let mut n = 0;
    let mut overflow = false;
    loop {
        let b = link.get();
        if b == 0 {
            return (!overflow).then_some(n);
        }
        match rx.get_mut(n) {
            Some(slot) => {
                *slot = b;
                n += 1;
            }
            None => overflow = true,
        }
    }
}

fn send(link: &mut impl Link, reply: &Reply, scratch: &mut [u8], tx: &mut [u8]) {
    // Every reply fits: the largest is a few dozen bytes.
    if let Ok(n) = encode(reply, scratch, tx) {
        for &b in tx.get(..n).unwrap_or(&[]) {
            link.put(b);
        }
    }
}

/// Serves requests over `link` (ready to receive) for ever with the embedded model.
pub fn serve(model_bytes: &'static [u8], mut link: impl Link) -> ! {
    let counter = cycle_counter();
    // SAFETY: single-threaded, no interrupts use these buffers, and this function never
    // returns, so these are the only references to them.
    let (rx, scratch, tx) = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(RX),
            &mut *core::ptr::addr_of_mut!(SCRATCH),
            &mut *core::ptr::addr_of_mut!(TX),
        )
    };
    let model = QModel::new(model_bytes).ok();
    let mut params: Option<Params> = None;
    // The receiver is on: from here no byte the host sends is lost.
    let ready = Reply::Ready {
        version: PROTOCOL_VERSION,
    };
    send(&mut link, &ready, scratch, tx);
    loop {
        let reply = match read_frame(&mut link, rx) {
            None => Reply::Error {
                code: ErrorCode::Frame,
            },
            Some(n) => match decode::<Request>(rx.get_mut(..n).unwrap_or(&mut [])) {
                Err(_) => Reply::Error {
                    code: ErrorCode::Frame,
                },
                Ok(Request::Hello { version, params: p }) => match &model {
                    _ if version != PROTOCOL_VERSION => Reply::Error {
                        code: ErrorCode::Version,
                    },
                    None => Reply::Error {
                        code: ErrorCode::Model,
                    },
                    Some(_) if p.check().is_err() => Reply::Error {
                        code: ErrorCode::Params,
                    },
                    Some(m) => {
                        let d = m.header().dims();
                        params = Some(p);
                        Reply::Hello {
                            version: PROTOCOL_VERSION,
                            model_crc: model_crc(model_bytes),
                            n_uav: d.n_uav as u16,
                            n_gt: d.n_gt as u16,
                            n_int: d.n_int as u16,
                            hidden: d.hidden as u16,
                            obs_layout: d.layout.version() as u8,
                            net_kind: match m.net() {
                                onboard::blob::NetLayout::Mlp(_) => 0,
                                onboard::blob::NetLayout::Set(..) => 1,
                            },
                        }
                    }
                },
                Ok(Request::Decide { slot, view }) => match (&model, &params) {
                    (Some(m), Some(p)) => {
                        let actor = m.actor(usize::from(view.id));
                        let start = counter.as_ref().map(|_| DWT::cycle_count());
                        let decided = decide(&actor, &view, p, GREEDY);
                        let cycles = start.map(|s| DWT::cycle_count().wrapping_sub(s));
                        match decided {
                            Ok(o) => Reply::Decision {
                                slot,
                                uav: view.id,
                                decision: o.decision,
                                cycles,
                            },
                            Err(_) => Reply::Error {
                                code: ErrorCode::View,
                            },
                        }
                    }
                    _ => Reply::Error {
                        code: ErrorCode::NotReady,
                    },
                },
            },
        };
        send(&mut link, &reply, scratch, tx);
    }
}
