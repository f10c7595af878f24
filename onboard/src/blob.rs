//! The quantized model blob and its zero-copy view; the int8 inference path.
//!
//! **API Boundary** — the blob format, version 2 (all integers little-endian):
//!
//! | offset | size | field |
//! | --- | --- | --- |
//! | 0 | 4 | magic `MHN8` |
//! | 4 | 2 | format version = 2 |
//! | 6 | 2 | header length `hl` |
//! | 8 | hl | [`Header`], postcard-encoded |
//! | 8 + hl | 4 | payload length `pl` |
//! | 12 + hl | pl | payload: `n_actors` actor sections |
//! | 12 + hl + pl | 4 | CRC-32 (IEEE) of every byte before it (prefix, header, payload) |
//!
//! The CRC is checked first, before any field is decoded, so a corrupted header (a checkpoint
//! interval, a dimension, a method) can never yield a model. Version 1 (CRC over the payload
//! only) is refused with a "re-export" message.
//!
//! Actor section (D = observation length, H = hidden width, O = head outputs):
//!
//! | field | type | count |
//! | --- | --- | --- |
//! | input scale s_in | f32 | 1 |
//! | input zero point z_in, hidden zero points z_1, z_2 | i32 | 3 |
//! | κ_sch, κ_tra, κ_int | f32 | 3 |
//! | W1, b1, M1, shift1 | i8, i32, i32, i32 | H·D, H, H, H |
//! | W2, b2, M2, shift2 | i8, i32, i32, i32 | H·H, H, H, H |
//! | W3, b3, deq3 | i8, i32, f32 | O·H, O, O |
//!
//! Integer semantics (TFLite/CMSIS-NN): weights symmetric per output channel; activations
//! per-tensor with zero point; b = round(b_f/(s_x s_w)) − z_x Σ_i w_q (the zero-point term is
//! folded in at export); y = clamp(z_y + MBQM(acc, M, shift), z_y if ReLU else −128, 127). The
//! head layer is not requantized: logit = acc · deq3 with deq3 = s_h2 · s_w3 per channel.
//!
//! [`QModel::new`] validates everything once (magic, version, header, capacities, exact
//! length, CRC, zero points, shifts, finite scales); after that no accessor and no inference
//! call can fail or panic — the view only reads bytes at offsets it has checked.

use crate::config::{MAX_HIDDEN, MAX_INTERVALS, MAX_OBS, MAX_OUT, MAX_UAV};
use crate::mlp::{check_dims, Dims, Network};
use crate::obs::OBS_LAYOUT_VERSION;
use crate::quant::{multiply_by_quantized_multiplier, quantize};
use serde::{Deserialize, Serialize};

/// Magic bytes of a blob.
pub const MAGIC: [u8; 4] = *b"MHN8";
/// Blob format version.
pub const FORMAT_VERSION: u16 = 2;
/// Bytes of the trailing CRC.
pub const CRC_LEN: usize = 4;
/// Bytes before the header.
pub const PREFIX_LEN: usize = 8;
/// Bytes of the actor prelude (s_in, z_in, z_1, z_2, κ).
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
    /// Observation layout version ([`OBS_LAYOUT_VERSION`]).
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
    /// The observation layout differs from this runtime's.
    ObsLayoutMismatch(u16),
    /// Dimensions beyond onboard capacity, or inconsistent.
    BadDims,
    /// The payload length differs from the one the dimensions imply, or trailing bytes.
    BadLength,
    /// The CRC over the blob does not match.
    BadCrc,
    /// A zero point, shift, multiplier or scale is out of range.
    BadQuantParams,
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
                    "blob was built for observation layout {v}, runtime has {OBS_LAYOUT_VERSION}"
                )
            }
            BlobError::BadDims => {
                f.write_str("blob dimensions exceed onboard capacity or are inconsistent")
            }
            BlobError::BadLength => f.write_str("blob length does not match its dimensions"),
            BlobError::BadCrc => f.write_str("blob CRC mismatch (the file is corrupted)"),
            BlobError::BadQuantParams => f.write_str("blob quantization parameters out of range"),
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
    /// Input zero point z_in (i32).
    pub const Z_IN: usize = 4;
    /// Zero point of the first hidden layer (i32).
    pub const Z1: usize = 8;
    /// Zero point of the second hidden layer (i32).
    pub const Z2: usize = 12;
    /// κ_sch, κ_tra, κ_int (3 × f32).
    pub const KAPPA: usize = 16;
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

/// A validated blob.
#[derive(Debug, Clone, Copy)]
pub struct QModel<B: AsRef<[u8]>> {
    header: Header,
    layout: ActorLayout,
    /// The whole blob (borrowed, as the firmware's flash image, or owned, as a host's file).
    bytes: B,
    /// Where the payload lies in `bytes`: `payload.0..payload.1`.
    payload: (usize, usize),
}

#[inline]
fn rd_u32(b: &[u8], at: usize) -> u32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        w.copy_from_slice(s);
    }
    u32::from_le_bytes(w)
}

#[inline]
fn rd_i32(b: &[u8], at: usize) -> i32 {
    rd_u32(b, at) as i32
}

#[inline]
fn rd_f32(b: &[u8], at: usize) -> f32 {
    f32::from_bits(rd_u32(b, at))
}

impl<B: AsRef<[u8]>> QModel<B> {
    /// Validates `bytes` as a blob, keeping them (a `&[u8]` borrows, a `Vec<u8>` is owned, as
    /// smoltcp's packet views). After `Ok`, inference cannot fail.
    pub fn new(storage: B) -> Result<QModel<B>, BlobError> {
        let payload = validate(storage.as_ref())?;
        Ok(QModel {
            header: payload.0,
            layout: payload.1,
            bytes: storage,
            payload: payload.2,
        })
    }

    fn section(&self, a: usize) -> &[u8] {
        let (start, end) = self.payload;
        let payload = self.bytes.as_ref().get(start..end).unwrap_or(&[]);
        section(&self.header, &self.layout, payload, a)
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Payload bytes per actor.
    pub fn actor_len(&self) -> usize {
        self.layout.len
    }

    /// The actor that flies UAV `uav`: section `uav` when there is one per UAV, else the
    /// shared section 0 (also for an out-of-range `uav`).
    pub fn actor(&self, uav: usize) -> QActor<'_> {
        let a = if usize::from(self.header.n_actors) > uav {
            uav
        } else {
            0
        };
        QActor {
            dims: self.header.dims(),
            method: self.header.method,
            layout: self.layout,
            s: self.section(a),
        }
    }
}

/// Everything [`QModel::new`] checks, once for every storage type: the header, the layout and
/// where the payload lies.
fn validate(bytes: &[u8]) -> Result<(Header, ActorLayout, (usize, usize)), BlobError> {
    let prefix = bytes.get(..PREFIX_LEN).ok_or(BlobError::Truncated)?;
    if prefix[..4] != MAGIC {
        return Err(BlobError::BadMagic);
    }
    let version = u16::from_le_bytes([prefix[4], prefix[5]]);
    if version != FORMAT_VERSION {
        return Err(BlobError::UnsupportedVersion(version));
    }
    // The CRC covers every byte before it: check it before decoding anything else.
    let body_end = bytes
        .len()
        .checked_sub(CRC_LEN)
        .filter(|&e| e >= PREFIX_LEN)
        .ok_or(BlobError::Truncated)?;
    let (covered, stored) = bytes.split_at(body_end);
    if crc32(covered) != rd_u32(stored, 0) {
        return Err(BlobError::BadCrc);
    }
    let hl = usize::from(u16::from_le_bytes([prefix[6], prefix[7]]));
    let header_bytes = covered
        .get(PREFIX_LEN..PREFIX_LEN + hl)
        .ok_or(BlobError::Truncated)?;
    let (header, rest): (Header, &[u8]) =
        postcard::take_from_bytes(header_bytes).map_err(|_| BlobError::BadHeader)?;
    if !rest.is_empty() {
        return Err(BlobError::BadHeader);
    }
    if header.method == Method::LstmMappo {
        return Err(BlobError::BadHeader);
    }
    if header.obs_layout != OBS_LAYOUT_VERSION {
        return Err(BlobError::ObsLayoutMismatch(header.obs_layout));
    }
    let dims = header.dims();
    check_dims(&dims).map_err(|_| BlobError::BadDims)?;
    let n_int = usize::from(header.n_int);
    let iv = &header.intervals[..n_int];
    if iv.first() == Some(&0) || !iv.iter().zip(iv.iter().skip(1)).all(|(a, b)| a < b) {
        return Err(BlobError::BadDims);
    }
    let n_actors = usize::from(header.n_actors);
    if n_actors == 0 || n_actors > MAX_UAV {
        return Err(BlobError::BadDims);
    }
    let layout = ActorLayout::new(&dims).ok_or(BlobError::BadDims)?;
    let start = PREFIX_LEN + hl;
    let lens = covered.get(start..start + 4).ok_or(BlobError::Truncated)?;
    let pl = rd_u32(lens, 0) as usize;
    let want = layout.len.checked_mul(n_actors).ok_or(BlobError::BadDims)?;
    if pl != want {
        return Err(BlobError::BadLength);
    }
    let body = start + 4;
    let end = body.checked_add(pl).ok_or(BlobError::BadLength)?;
    if covered.len() < end {
        return Err(BlobError::Truncated);
    }
    if covered.len() != end {
        return Err(BlobError::BadLength);
    }
    let payload = covered.get(body..end).unwrap_or(&[]);
    for a in 0..n_actors {
        check_actor(&header, &layout, section(&header, &layout, payload, a))?;
    }
    Ok((header, layout, (body, end)))
}

/// Section `a` of the payload (the last one for an out-of-range `a`).
fn section<'p>(header: &Header, layout: &ActorLayout, payload: &'p [u8], a: usize) -> &'p [u8] {
    let len = layout.len;
    let a = a.min(usize::from(header.n_actors).saturating_sub(1));
    payload.get(a * len..(a + 1) * len).unwrap_or(&[])
}

/// The quantization parameters of one actor section `s`: zero points in range, scales finite
/// and positive, multipliers non-negative, shifts in [−31, 30].
fn check_actor(header: &Header, layout: &ActorLayout, s: &[u8]) -> Result<(), BlobError> {
    let d = header.dims();
    let zp_ok = |z: i32| (-128..=127).contains(&z);
    let s_in = rd_f32(s, prelude::S_IN);
    if !(s_in.is_finite() && s_in > 0.0 && (1.0 / s_in).is_finite()) {
        return Err(BlobError::BadQuantParams);
    }
    for i in 0..3 {
        if !zp_ok(rd_i32(s, prelude::Z_IN + 4 * i)) {
            return Err(BlobError::BadQuantParams);
        }
        if !rd_f32(s, prelude::KAPPA + 4 * i).is_finite() {
            return Err(BlobError::BadQuantParams);
        }
    }
    for (m_at, sh_at) in [(layout.m1, layout.sh1), (layout.m2, layout.sh2)] {
        for c in 0..d.hidden {
            let m = rd_i32(s, m_at + 4 * c);
            let sh = rd_i32(s, sh_at + 4 * c);
            if m < 0 || !(-31..=30).contains(&sh) {
                return Err(BlobError::BadQuantParams);
            }
        }
    }
    for c in 0..d.out() {
        if !rd_f32(s, layout.deq3 + 4 * c).is_finite() {
            return Err(BlobError::BadQuantParams);
        }
    }
    Ok(())
}

/// One validated int8 actor.
#[derive(Debug, Clone, Copy)]
pub struct QActor<'a> {
    dims: Dims,
    method: Method,
    layout: ActorLayout,
    s: &'a [u8],
}

/// Integer intermediates of one int8 forward pass (for golden-model comparison).
#[derive(Debug, Clone, PartialEq)]
pub struct QTrace {
    /// Quantized input.
    pub x: [i8; MAX_OBS],
    /// First hidden layer.
    pub h1: [i8; MAX_HIDDEN],
    /// Second hidden layer.
    pub h2: [i8; MAX_HIDDEN],
    /// Head accumulators.
    pub acc3: [i32; MAX_OUT],
}

impl Default for QTrace {
    fn default() -> Self {
        QTrace {
            x: [0; MAX_OBS],
            h1: [0; MAX_HIDDEN],
            h2: [0; MAX_HIDDEN],
            acc3: [0; MAX_OUT],
        }
    }
}

#[inline]
fn le_i32(b: &[u8]) -> i32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(..4) {
        w.copy_from_slice(s);
    }
    i32::from_le_bytes(w)
}

/// One requantized int8 layer: out[o] = clamp(z + MBQM(b[o] + Σ w[o][i] x[i], M[o], s[o])),
/// with `bmq` holding the biases, multipliers and shifts (i32 LE, `out.len()` each).
#[inline]
fn dense_q8(w: &[u8], bmq: &[u8], x: &[i8], out: &mut [i8], z_out: i32) {
    let h = out.len().min(MAX_HIDDEN);
    let mut acc = [0i32; MAX_HIDDEN];
    let acc = &mut acc[..h];
    let (b, rest) = bmq.split_at(bmq.len().min(4 * h));
    let (m, sh) = rest.split_at(rest.len().min(4 * h));
    for (a, bias) in acc.iter_mut().zip(b.chunks_exact(4)) {
        *a = le_i32(bias);
    }
    crate::kernel::matvec_i8(w, x, acc);
    for (((o, &a), m), sh) in out
        .iter_mut()
        .zip(acc.iter())
        .zip(m.chunks_exact(4))
        .zip(sh.chunks_exact(4))
    {
        let y = z_out.saturating_add(multiply_by_quantized_multiplier(a, le_i32(m), le_i32(sh)));
        // ReLU in the quantized domain: the real value 0 is z_out.
        *o = y.max(z_out).min(127) as i8;
    }
}

impl QActor<'_> {
    /// The int8 forward pass, recording the integer intermediates into `t`, and writing the
    /// dequantized head output into `out`.
    pub fn forward_traced(&self, obs: &[f32], t: &mut QTrace, out: &mut [f32; MAX_OUT]) {
        let d = self.dims;
        let (n_in, h, o) = (
            d.obs().min(MAX_OBS),
            d.hidden.min(MAX_HIDDEN),
            d.out().min(MAX_OUT),
        );
        let s = self.s;
        let inv = 1.0 / rd_f32(s, prelude::S_IN);
        let (z_in, z1, z2) = (
            rd_i32(s, prelude::Z_IN),
            rd_i32(s, prelude::Z1),
            rd_i32(s, prelude::Z2),
        );
        for (q, &x) in t.x[..n_in].iter_mut().zip(obs) {
            *q = quantize(x, inv, z_in);
        }
        let l = self.layout;
        let part = |a: usize, b: usize| s.get(a..b).unwrap_or(&[]);
        dense_q8(
            part(l.w1, l.b1),
            part(l.b1, l.w2),
            &t.x[..n_in],
            &mut t.h1[..h],
            z1,
        );
        dense_q8(
            part(l.w2, l.b2),
            part(l.b2, l.w3),
            &t.h1[..h],
            &mut t.h2[..h],
            z2,
        );
        let w3 = part(l.w3, l.b3);
        let b3 = part(l.b3, l.deq3);
        let deq = part(l.deq3, l.len);
        let acc = &mut t.acc3[..o];
        for (a, b) in acc.iter_mut().zip(b3.chunks_exact(4)) {
            *a = le_i32(b);
        }
        crate::kernel::matvec_i8(w3, &t.h2[..h], acc);
        for ((logit, &a), dq) in out.iter_mut().zip(acc.iter()).zip(deq.chunks_exact(4)) {
            *logit = a as f32 * f32::from_le_bytes([dq[0], dq[1], dq[2], dq[3]]);
        }
    }

    /// κ of this actor.
    pub fn kappa_values(&self) -> [f32; 3] {
        let k = prelude::KAPPA;
        [
            rd_f32(self.s, k),
            rd_f32(self.s, k + 4),
            rd_f32(self.s, k + 8),
        ]
    }
}

impl Network for QActor<'_> {
    fn dims(&self) -> Dims {
        self.dims
    }
    fn kappa(&self) -> [f32; 3] {
        self.kappa_values()
    }
    fn uses_priors(&self) -> bool {
        self.method.uses_priors()
    }
    fn forward(&self, obs: &[f32], out: &mut [f32; MAX_OUT]) {
        let mut t = QTrace::default();
        self.forward_traced(obs, &mut t, out);
    }
}
