//! The hardware-in-the-loop serial protocol, version [`PROTOCOL_VERSION`]: one definition for
//! the simulator (`host-sim --policy hil:…`) and the firmware (`firmware/`, feature `hil`).
//!
//! At boot, once its serial port receives, the firmware sends [`Reply::Ready`] unasked: a host
//! that starts the firmware (QEMU) waits for it before its first request, because a UART
//! that is not yet enabled drops what arrives (QEMU's STM32 USART does; a real one too), and
//! a host that finds a board already running ignores it wherever it comes.
//!
//! Then lock-step: the host sends one [`Request`] and waits for one [`Reply`]. First a
//! [`Request::Hello`] with the protocol version and the mission's [`Params`]; the firmware
//! answers [`Reply::Hello`] with its version and the model it was flashed with (CRC-32 of the
//! blob, dimensions, observation layout), so the host refuses a firmware with another model
//! before the first slot. Then per slot and UAV a [`Request::Decide`] (the slot index and the
//! UAV's [`LocalView`]: what the UAV knows, nothing more), answered by [`Reply::Decision`].
//! Anything the firmware cannot act on is answered by [`Reply::Error`] with its
//! [`ErrorCode`], never by silence.
//!
//! Frame: `COBS(payload ‖ CRC-32(payload) as u32 LE) ‖ 0x00`, the payload the message in
//! postcard. COBS makes 0x00 the frame delimiter (a receiver that lost sync waits for the next
//! one); the CRC (ISO-HDLC, the blob's) catches a corrupted byte that COBS and postcard would
//! let through. COBS is written here (`cobs_encode`, `cobs_decode_in_place`, a few lines
//! each) rather than taken from the `cobs` crate postcard itself uses: that crate's decoder
//! indexes without bounds checks the compiler can remove, so it leaves panic paths in the
//! firmware (whose link-time proof refuses them); postcard's own COBS flavor decodes through
//! the same crate. The tests check both against the `cobs` crate on random frames, byte for
//! byte. The CRC-32 is the blob's.

use crate::blob::crc32;
use crate::decide::Decision;
use crate::params::Params;
use crate::view::LocalView;
use serde::{Deserialize, Serialize};

/// The protocol version both ends must share. 2: [`Params`] gained `gnss_k` (safety v2);
/// 3: [`Reply::Hello`] gained `net_kind` (the GT-set network, blob format 4); 4:
/// [`Reply::Ready`] at boot (the STM32F405 firmware, issue 40).
pub const PROTOCOL_VERSION: u16 = 4;

/// The longest encoded frame, delimiter included: a view at the runtime's capacities
/// (`MAX_GT` GTs, `MAX_UAV − 1` neighbours) is under 3 KiB of postcard.
pub const MAX_FRAME: usize = 4096;

/// The model identity [`Reply::Hello`] reports: the blob's own CRC-32, over every byte
/// before its 4-byte CRC field. (The CRC of the whole blob would be the same constant for
/// every valid blob: a CRC over data followed by its own CRC is the residue.)
pub fn model_crc(blob: &[u8]) -> u32 {
    crc32(blob.get(..blob.len().saturating_sub(4)).unwrap_or(&[]))
}

/// What the host sends.
// Decide carries a whole view (2.7 KiB), Hello a few hundred bytes; without `alloc` there is
// no box to even them out, and one request exists at a time.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// Opens a session: the host's protocol version and the mission's constants.
    Hello {
        /// [`PROTOCOL_VERSION`] of the host.
        version: u16,
        /// The mission's constants (checked by the firmware with [`Params::check`]).
        params: Params,
    },
    /// Decide one slot for the UAV of `view`.
    Decide {
        /// The slot t, from 1.
        slot: u32,
        /// What the UAV knows at slot start.
        view: LocalView,
    },
}

/// What the firmware answers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Reply {
    /// The session is open.
    Hello {
        /// [`PROTOCOL_VERSION`] of the firmware.
        version: u16,
        /// [`model_crc`] of the blob the firmware was flashed with.
        model_crc: u32,
        /// The model's U.
        n_uav: u16,
        /// The model's K (a GT-set network: K_max, and it serves any K up to it).
        n_gt: u16,
        /// The model's |𝓛^int|.
        n_int: u16,
        /// The model's hidden width.
        hidden: u16,
        /// The observation layout the model reads (1, 2, 3).
        obs_layout: u8,
        /// 0 the paper's MLP (blob format 3), 1 the GT-set network (format 4).
        net_kind: u8,
    },
    /// The decision of one slot, echoing the request's slot and UAV.
    Decision {
        /// The slot of the request.
        slot: u32,
        /// The UAV of the request's view.
        uav: u8,
        /// GT, move, interval index.
        decision: Decision,
        /// CPU cycles the decision took, where the target counts them (the DWT cycle counter
        /// of a Cortex-M3/M4/M7); `None` where it has none (QEMU: count instructions with
        /// `../shared/tools/qemu-insncount`, as `scripts/firmware-check.sh` does).
        cycles: Option<u32>,
    },
    /// The request could not be acted on.
    Error {
        /// Why.
        code: ErrorCode,
    },
    /// Sent once at boot, unasked, when the firmware's serial port receives.
    Ready {
        /// [`PROTOCOL_VERSION`] of the firmware.
        version: u16,
    },
}

/// Why the firmware refused a request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ErrorCode {
    /// The frame was longer than [`MAX_FRAME`], not COBS, failed its CRC, or is not a
    /// [`Request`].
    Frame,
    /// Another protocol version.
    Version,
    /// The firmware's model blob was refused (`QModel::new`).
    Model,
    /// The hello's parameters failed [`Params::check`].
    Params,
    /// A decision was asked before a hello.
    NotReady,
    /// The view does not fit the model (`DecideError`).
    View,
}

/// Why a frame could not be read or written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FrameError {
    /// The output buffer is too small, or the input exceeds [`MAX_FRAME`].
    TooLong,
    /// Not a valid COBS frame.
    Cobs,
    /// The CRC over the payload does not match.
    Crc,
    /// The payload is not a message of the expected type.
    Payload,
}

/// Encodes `msg` as one frame into `out` (delimiter included); returns its length.
/// `scratch` holds the payload before COBS (at least [`MAX_FRAME`] bytes is always enough).
pub fn encode<T: Serialize>(
    msg: &T,
    scratch: &mut [u8],
    out: &mut [u8],
) -> Result<usize, FrameError> {
    let n = postcard::to_slice(msg, scratch)
        .map_err(|_| FrameError::TooLong)?
        .len();
    let crc = crc32(scratch.get(..n).ok_or(FrameError::TooLong)?);
    scratch
        .get_mut(n..n + 4)
        .ok_or(FrameError::TooLong)?
        .copy_from_slice(&crc.to_le_bytes());
    let raw = scratch.get(..n + 4).ok_or(FrameError::TooLong)?;
    // COBS adds one byte per 254 and the delimiter.
    if out.len() < raw.len() + raw.len() / 254 + 2 || raw.len() + raw.len() / 254 + 2 > MAX_FRAME {
        return Err(FrameError::TooLong);
    }
    let len = cobs_encode(raw, out).ok_or(FrameError::TooLong)?;
    *out.get_mut(len).ok_or(FrameError::TooLong)? = 0;
    Ok(len + 1)
}

/// COBS-encodes `src` into `out` (no delimiter); returns the encoded length, `None` if `out`
/// is too small. Each run of up to 254 non-zero bytes is preceded by its length + 1.
pub fn cobs_encode(src: &[u8], out: &mut [u8]) -> Option<usize> {
    // `code_at`: where the current run's length byte goes; a run that reached 254 bytes is
    // closed, and the next one opens only if another byte follows (as the `cobs` crate does).
    if src.is_empty() {
        return Some(0);
    }
    let (mut code_at, mut w, mut code, mut closed) = (0, 1, 1u8, false);
    *out.get_mut(0)? = 0;
    for &b in src {
        if closed {
            code_at = w;
            *out.get_mut(w)? = 0;
            w += 1;
            code = 1;
            closed = false;
        }
        if b == 0 {
            *out.get_mut(code_at)? = code;
            code_at = w;
            *out.get_mut(w)? = 0;
            w += 1;
            code = 1;
        } else {
            *out.get_mut(w)? = b;
            w += 1;
            code += 1;
            if code == 0xFF {
                *out.get_mut(code_at)? = code;
                closed = true;
            }
        }
    }
    if !closed {
        *out.get_mut(code_at)? = code;
    }
    Some(w)
}

/// Decodes a COBS frame (no delimiter) in place; returns the decoded length, `None` for a
/// frame that is not COBS (a zero byte, or a run longer than the frame).
pub fn cobs_decode_in_place(buf: &mut [u8]) -> Option<usize> {
    let (mut r, mut w) = (0, 0);
    while r < buf.len() {
        let code = usize::from(*buf.get(r)?);
        if code == 0 || r + code > buf.len() {
            return None;
        }
        r += 1;
        for _ in 1..code {
            let b = *buf.get(r)?;
            if b == 0 {
                return None;
            }
            *buf.get_mut(w)? = b;
            r += 1;
            w += 1;
        }
        if code != 0xFF && r < buf.len() {
            *buf.get_mut(w)? = 0;
            w += 1;
        }
    }
    Some(w)
}

/// Decodes one frame (without its 0x00 delimiter) in place and checks its CRC; the message
/// borrows nothing from the buffer.
pub fn decode<T: for<'de> Deserialize<'de>>(frame: &mut [u8]) -> Result<T, FrameError> {
    if frame.len() > MAX_FRAME {
        return Err(FrameError::TooLong);
    }
    let n = cobs_decode_in_place(frame).ok_or(FrameError::Cobs)?;
    if n < 4 {
        return Err(FrameError::Cobs);
    }
    let (payload, crc) = frame
        .get(..n)
        .and_then(|f| f.split_at_checked(n - 4))
        .ok_or(FrameError::Cobs)?;
    let mut want = [0u8; 4];
    want.copy_from_slice(crc);
    if crc32(payload) != u32::from_le_bytes(want) {
        return Err(FrameError::Crc);
    }
    postcard::from_bytes(payload).map_err(|_| FrameError::Payload)
}
