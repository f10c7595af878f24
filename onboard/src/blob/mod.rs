//! The quantized model blob: its format (this file) and its zero-copy view with the quantized
//! inference path, int8 weights and int16 activations (`view`: [`QModel`], [`QActor`]).
//!
//! **API Boundary** — the blob format, version 3 for the paper's MLP (all integers
//! little-endian); version 4, the GT-set network, has the same framing with its own header and
//! sections (`set.rs`: [`SetHeader`], [`SetLayout`]):
//!
//! | offset | size | field |
//! | --- | --- | --- |
//! | 0 | 4 | magic `MHN8` |
//! | 4 | 2 | format version = 3 |
//! | 6 | 2 | header length `hl` |
//! | 8 | hl | [`Header`], postcard-encoded |
//! | 8 + hl | 4 | payload length `pl` |
//! | 12 + hl | pl | payload: `n_actors` actor sections |
//! | 12 + hl + pl | 4 | CRC-32 (IEEE) of every byte before it (prefix, header, payload) |
//!
//! The CRC is checked first, before any field is decoded, so a corrupted header (a checkpoint
//! interval, a dimension, a method) can never yield a model. Versions 1 (CRC over the payload
//! only) and 2 (int8 activations with zero points) are refused with a "re-export" message.
//!
//! Actor section (D = observation length, H = hidden width, O = head outputs):
//!
//! | field | type | count |
//! | --- | --- | --- |
//! | input scale s_in | f32 | 1 |
//! | κ_sch, κ_tra, κ_int | f32 | 3 |
//! | W1, b1, M1, shift1 | i8, i32, i32, i32 | H·D, H, H, H |
//! | W2, b2, M2, shift2 | i8, i32, i32, i32 | H·H, H, H, H |
//! | W3, b3, deq3 | i8, i32, f32 | O·H, O, O |
//!
//! Integer semantics (TFLite's 16x8 scheme, CMSIS-NN's s16 kernels): weights int8, symmetric
//! per output channel; activations int16, symmetric per tensor (zero point 0): the input
//! q = clamp(round(x/s_in), −32768, 32767), the hidden layers
//! y = clamp(MBQM(b + acc, M, shift), 0, 32767) (ReLU), with b = round(b_f/(s_x s_w)); the
//! head layer is not requantized: logit = (b + acc) · deq3 with deq3 = s_h2 · s_w3 per channel.
//! Every sum is exact: the validator admits a row only if 32768 Σ_i |w_i| + |b| < 2³¹, the
//! largest |b + acc| any input can give.
//!
//! [`QModel::new`] validates everything once (magic, version, header, capacities, exact
//! length, CRC, shifts, finite scales, the accumulator bound); after that no accessor and no
//! inference call can fail or panic — the view only reads bytes at offsets it has checked.

use crate::config::{MAX_HIDDEN, MAX_INTERVALS, MAX_OBS, MAX_OUT, MAX_UAV};
use crate::mlp::{check_dims, Dims, Network};
use crate::obs::ObsLayout;
use crate::quant::{quantize, requantize_relu};
use serde::{Deserialize, Serialize};

mod encoder;
mod set;
mod view;
pub use set::{
    set_prelude, CrcProbe, LayerAt, NoProbe, Probe, SetHeader, SetLayout, NET_KIND_SET,
    SET_FORMAT_VERSION,
};
pub use view::{NetLayout, QActor, QModel, QTrace};

/// Magic bytes of a blob.
pub const MAGIC: [u8; 4] = *b"MHN8";
/// Blob format version.
pub const FORMAT_VERSION: u16 = 3;
/// Bytes of the trailing CRC.
pub const CRC_LEN: usize = 4;
/// Bytes before the header.
pub const PREFIX_LEN: usize = 8;
/// Bytes of the actor prelude (s_in, κ).
pub const PRELUDE_LEN: usize = prelude::KAPPA + 3 * 4;

/// Which method produced the weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Method {
    /// MA-HEAD-Net: priors and learned gates.
    MaHeadNet,
    /// MAPPO: the same actor without priors (ζ ≡ 1).
    Mappo,
    /// Fixed-Gate ablation: priors, gates frozen (zero gate weights, constant bias).
    FixedGate,
    /// HAPPO: separate actors, no priors.
    Happo,
    /// LSTM-MAPPO: a recurrent actor without priors. Trained and evaluated on the host only:
    /// the blob format has no recurrent layer, so [`QModel::new`] rejects it.
    LstmMappo,
}

impl Method {
    /// Every method an onboard blob can hold.
    pub const ALL: [Method; 5] = [
        Method::MaHeadNet,
        Method::Mappo,
        Method::FixedGate,
        Method::Happo,
        Method::LstmMappo,
    ];

    /// The CLI name: `ma-head-net`, `mappo`, `fixed-gate`, `happo`, `lstm-mappo`.
    pub fn name(self) -> &'static str {
        match self {
            Method::MaHeadNet => "ma-head-net",
            Method::Mappo => "mappo",
            Method::FixedGate => "fixed-gate",
            Method::Happo => "happo",
            Method::LstmMappo => "lstm-mappo",
        }
    }

    /// The method of a CLI name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether the method fuses rule priors.
    pub fn uses_priors(self) -> bool {
        matches!(self, Method::MaHeadNet | Method::FixedGate)
    }
}

/// The blob header (postcard-encoded).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Header {
    /// Observation layout version ([`ObsLayout::version`]: 1, 2 or 3).
    pub obs_layout: u16,
    /// Method.
    pub method: Method,
    /// UAVs the observation is laid out for.
    pub n_uav: u8,
    /// GTs K.
    pub n_gt: u16,
    /// Hidden width.
    pub hidden: u16,
    /// Number of entries of `intervals` in use.
    pub n_int: u8,
    /// 𝓛^int in mini-slots (first `n_int` entries).
    pub intervals: [u16; MAX_INTERVALS],
    /// Number of actor sections (1 = shared by every UAV, else one per UAV).
    pub n_actors: u8,
}

impl Header {
    /// The actors' shape.
    pub fn dims(&self) -> Dims {
        Dims {
            n_uav: usize::from(self.n_uav),
            n_gt: usize::from(self.n_gt),
            n_int: usize::from(self.n_int),
            hidden: usize::from(self.hidden),
            layout: ObsLayout::from_version(self.obs_layout).unwrap_or_default(),
        }
    }
}

/// Why a blob was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum BlobError {
    /// Shorter than the fixed prefix, or than its stated lengths.
    Truncated,
    /// Wrong magic bytes.
    BadMagic,
    /// Unsupported format version.
    UnsupportedVersion(u16),
    /// The header does not decode.
    BadHeader,
    /// An observation layout this runtime does not read.
    ObsLayoutMismatch(u16),
    /// Dimensions beyond onboard capacity, or inconsistent.
    BadDims,
    /// The payload length differs from the one the dimensions imply, or trailing bytes.
    BadLength,
    /// The CRC over the blob does not match.
    BadCrc,
    /// A shift, multiplier or scale is out of range, or a layer row whose sums could leave
    /// i32.
    BadQuantParams,
    /// A version-4 blob of a network kind this runtime does not know.
    UnknownNetKind(u8),
    /// A version-4 blob whose K_max exceeds [`crate::config::MAX_GT`].
    KMaxTooLarge(u16),
}

impl core::fmt::Display for BlobError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BlobError::Truncated => f.write_str("blob is truncated"),
            BlobError::BadMagic => f.write_str("not a model blob (bad magic)"),
            BlobError::UnsupportedVersion(v) if *v < FORMAT_VERSION => write!(
                f,
                "blob format version {v} is older than this runtime's {FORMAT_VERSION}: \
                 re-export the model (`trainer export`, or `trainer quantize`)"
            ),
            BlobError::UnsupportedVersion(v) => write!(f, "unsupported blob version {v}"),
            BlobError::BadHeader => f.write_str("blob header does not decode"),
            BlobError::ObsLayoutMismatch(v) => {
                write!(
                    f,
                    "blob was built for observation layout {v}; this runtime reads layouts 1, 2 and 3"
                )
            }
            BlobError::BadDims => {
                f.write_str("blob dimensions exceed onboard capacity or are inconsistent")
            }
            BlobError::BadLength => f.write_str("blob length does not match its dimensions"),
            BlobError::BadCrc => f.write_str("blob CRC mismatch (the file is corrupted)"),
            BlobError::BadQuantParams => f.write_str("blob quantization parameters out of range"),
            BlobError::UnknownNetKind(k) => write!(
                f,
                "blob holds network kind {k}; this runtime reads kind {NET_KIND_SET} (the GT-set network) in format 4"
            ),
            BlobError::KMaxTooLarge(k) => write!(
                f,
                "blob serves up to K_max = {k} GTs; this runtime holds at most {}",
                crate::config::MAX_GT
            ),
        }
    }
}

impl core::error::Error for BlobError {}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320). Written by hand: none of the
/// project's crates provide it, and it is a dozen lines with a table built at compile time.
pub fn crc32(bytes: &[u8]) -> u32 {
    !crc32_update(!0, bytes)
}

/// One step of [`crc32`] over data arriving in pieces: start from `!0`, feed every piece, and
/// invert the end state (`crc32(ab) == !crc32_update(crc32_update(!0, a), b)`).
pub fn crc32_update(state: u32, bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut crc = state;
    for &b in bytes {
        crc = TABLE[((crc ^ u32::from(b)) & 0xFF) as usize] ^ (crc >> 8);
    }
    crc
}

/// Byte offsets of the actor prelude's fields (the table in the module docs); the reader and
/// the exporter (`trainer::quantize`) both place them through these names.
pub mod prelude {
    /// Input scale s_in (f32).
    pub const S_IN: usize = 0;
    /// κ_sch, κ_tra, κ_int (3 × f32).
    pub const KAPPA: usize = 4;
}

/// Byte offsets of the parts of one actor section, relative to the section start (after the
/// prelude of [`prelude`]): each field's range is `field..next field`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ActorLayout {
    /// W1 (i8, H·D).
    pub w1: usize,
    /// b1 (i32, H).
    pub b1: usize,
    /// M1 (i32, H).
    pub m1: usize,
    /// shift1 (i32, H).
    pub sh1: usize,
    /// W2 (i8, H·H).
    pub w2: usize,
    /// b2 (i32, H).
    pub b2: usize,
    /// M2 (i32, H).
    pub m2: usize,
    /// shift2 (i32, H).
    pub sh2: usize,
    /// W3 (i8, O·H).
    pub w3: usize,
    /// b3 (i32, O).
    pub b3: usize,
    /// deq3 (f32, O).
    pub deq3: usize,
    /// Total bytes of the section.
    pub len: usize,
}

impl ActorLayout {
    /// The layout for `dims`, `None` on arithmetic overflow.
    pub fn new(d: &Dims) -> Option<ActorLayout> {
        let (n_in, h, o) = (d.obs(), d.hidden, d.out());
        let i32s = |n: usize| n.checked_mul(4);
        let w1 = PRELUDE_LEN;
        let b1 = w1.checked_add(h.checked_mul(n_in)?)?;
        let m1 = b1.checked_add(i32s(h)?)?;
        let sh1 = m1.checked_add(i32s(h)?)?;
        let w2 = sh1.checked_add(i32s(h)?)?;
        let b2 = w2.checked_add(h.checked_mul(h)?)?;
        let m2 = b2.checked_add(i32s(h)?)?;
        let sh2 = m2.checked_add(i32s(h)?)?;
        let w3 = sh2.checked_add(i32s(h)?)?;
        let b3 = w3.checked_add(o.checked_mul(h)?)?;
        let deq3 = b3.checked_add(i32s(o)?)?;
        let len = deq3.checked_add(i32s(o)?)?;
        Some(ActorLayout {
            w1,
            b1,
            m1,
            sh1,
            w2,
            b2,
            m2,
            sh2,
            w3,
            b3,
            deq3,
            len,
        })
    }
}
