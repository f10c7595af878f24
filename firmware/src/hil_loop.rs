//! The hardware-in-the-loop mode (feature `hil`): read a request frame from UART0, act, send
//! one reply frame; for ever. The protocol is `onboard::hil`; every request gets exactly one
//! reply, a frame the firmware cannot act on an error reply, never silence.

use crate::uart;
use onboard::blob::QModel;
use onboard::decide::{decide, GREEDY};
use onboard::hil::{
    decode, encode, model_crc, ErrorCode, Reply, Request, MAX_FRAME, PROTOCOL_VERSION,
};
use onboard::Params;

static mut RX: [u8; MAX_FRAME] = [0; MAX_FRAME];
static mut SCRATCH: [u8; MAX_FRAME] = [0; MAX_FRAME];
static mut TX: [u8; MAX_FRAME] = [0; MAX_FRAME];

/// Reads bytes up to the next 0x00 into `rx`; returns the frame's length, or `None` when it
/// was longer than the buffer (its bytes up to the delimiter are dropped).
fn read_frame(rx: &mut [u8]) -> Option<usize> {
    let mut n = 0;
    let mut overflow = false;
    loop {
        let b = uart::get();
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

fn send(reply: &Reply, scratch: &mut [u8], tx: &mut [u8]) {
    // Every reply fits: the largest is a few dozen bytes.
    if let Ok(n) = encode(reply, scratch, tx) {
        for &b in tx.get(..n).unwrap_or(&[]) {
            uart::put(b);
        }
    }
}

/// Serves requests for ever with the embedded model.
pub fn serve(model_bytes: &'static [u8]) -> ! {
    uart::init();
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
    loop {
        let reply = match read_frame(rx) {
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
                        }
                    }
                },
                Ok(Request::Decide { slot, view }) => match (&model, &params) {
                    (Some(m), Some(p)) => {
                        let actor = m.actor(usize::from(view.id));
                        match decide(&actor, &view, p, GREEDY) {
                            Ok(o) => Reply::Decision {
                                slot,
                                uav: view.id,
                                decision: o.decision,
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
        send(&reply, scratch, tx);
    }
}
