//! The zero-copy view of a blob: validated once by [`QModel::new`], then read at checked
//! offsets only; the quantized inference of one actor ([`QActor`], the [`Network`] the
//! decision pipeline runs).

use super::set::{self, SetSection};
use super::*;
use crate::setnet::SetDims;

/// The network of a validated blob and where its section's fields lie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NetLayout {
    /// The paper's MLP (format 3).
    Mlp(ActorLayout),
    /// The GT-set network (format 4).
    Set(SetDims, SetLayout),
}

impl NetLayout {
    /// Bytes of one actor section.
    pub fn section_len(&self) -> usize {
        match self {
            NetLayout::Mlp(l) => l.len,
            NetLayout::Set(_, l) => l.len,
        }
    }
}

/// A validated blob.
#[derive(Debug, Clone, Copy)]
pub struct QModel<B: AsRef<[u8]>> {
    header: Header,
    net: NetLayout,
    /// The whole blob (borrowed, as the firmware's flash image, or owned, as a host's file).
    bytes: B,
    /// Where the payload lies in `bytes`: `payload.0..payload.1`.
    payload: (usize, usize),
}

#[inline]
pub(super) fn rd_u32(b: &[u8], at: usize) -> u32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        w.copy_from_slice(s);
    }
    u32::from_le_bytes(w)
}

#[inline]
pub(super) fn rd_i32(b: &[u8], at: usize) -> i32 {
    rd_u32(b, at) as i32
}

#[inline]
pub(super) fn rd_f32(b: &[u8], at: usize) -> f32 {
    f32::from_bits(rd_u32(b, at))
}

impl<B: AsRef<[u8]>> QModel<B> {
    /// Validates `bytes` as a blob, keeping them (a `&[u8]` borrows, a `Vec<u8>` is owned, as
    /// smoltcp's packet views). After `Ok`, inference cannot fail.
    pub fn new(storage: B) -> Result<QModel<B>, BlobError> {
        let payload = validate(storage.as_ref())?;
        Ok(QModel {
            header: payload.0,
            net: payload.1,
            bytes: storage,
            payload: payload.2,
        })
    }

    fn section(&self, a: usize) -> &[u8] {
        let (start, end) = self.payload;
        let payload = self.bytes.as_ref().get(start..end).unwrap_or(&[]);
        section(&self.header, self.net.section_len(), payload, a)
    }

    /// The header (for a GT-set blob its version-3 view: `n_gt` = K_max, `hidden` = C).
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The network and its section layout.
    pub fn net(&self) -> &NetLayout {
        &self.net
    }

    /// The most GTs a view may hold: K for an MLP, K_max for a GT-set network (which serves
    /// any K up to it).
    pub fn max_gts(&self) -> usize {
        usize::from(self.header.n_gt)
    }

    /// Payload bytes per actor.
    pub fn actor_len(&self) -> usize {
        self.net.section_len()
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
            net: self.net,
            s: self.section(a),
        }
    }
}

/// Everything [`QModel::new`] checks, once for every storage type: the header, the network
/// layout and where the payload lies.
fn validate(bytes: &[u8]) -> Result<(Header, NetLayout, (usize, usize)), BlobError> {
    let prefix = bytes.get(..PREFIX_LEN).ok_or(BlobError::Truncated)?;
    if prefix[..4] != MAGIC {
        return Err(BlobError::BadMagic);
    }
    let version = u16::from_le_bytes([prefix[4], prefix[5]]);
    if version != FORMAT_VERSION && version != SET_FORMAT_VERSION {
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
    let (header, net) = if version == SET_FORMAT_VERSION {
        let (header, dims, layout) = set::decode(header_bytes)?;
        (header, NetLayout::Set(dims, layout))
    } else {
        let header = decode_mlp(header_bytes)?;
        let layout = ActorLayout::new(&header.dims()).ok_or(BlobError::BadDims)?;
        (header, NetLayout::Mlp(layout))
    };
    let n_int = usize::from(header.n_int);
    let iv = &header.intervals[..n_int.min(MAX_INTERVALS)];
    if n_int > MAX_INTERVALS
        || iv.first() == Some(&0)
        || !iv.iter().zip(iv.iter().skip(1)).all(|(a, b)| a < b)
    {
        return Err(BlobError::BadDims);
    }
    // One actor shared by every UAV, or one per UAV: any other count would leave some UAV
    // flying another's section.
    let n_actors = usize::from(header.n_actors);
    if n_actors == 0
        || n_actors > MAX_UAV
        || (n_actors != 1 && n_actors != usize::from(header.n_uav))
    {
        return Err(BlobError::BadDims);
    }
    let start = PREFIX_LEN + hl;
    let lens = covered.get(start..start + 4).ok_or(BlobError::Truncated)?;
    let pl = rd_u32(lens, 0) as usize;
    let want = net
        .section_len()
        .checked_mul(n_actors)
        .ok_or(BlobError::BadDims)?;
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
        let s = section(&header, net.section_len(), payload, a);
        match &net {
            NetLayout::Mlp(layout) => check_actor(&header, layout, s)?,
            NetLayout::Set(_, layout) => set::check_section(layout, s)?,
        }
    }
    Ok((header, net, (body, end)))
}

/// Decodes and checks a version-3 (MLP) header.
fn decode_mlp(header_bytes: &[u8]) -> Result<Header, BlobError> {
    let (header, rest): (Header, &[u8]) =
        postcard::take_from_bytes(header_bytes).map_err(|_| BlobError::BadHeader)?;
    if !rest.is_empty() {
        return Err(BlobError::BadHeader);
    }
    if header.method == Method::LstmMappo {
        return Err(BlobError::BadHeader);
    }
    if ObsLayout::from_version(header.obs_layout).is_none() {
        return Err(BlobError::ObsLayoutMismatch(header.obs_layout));
    }
    check_dims(&header.dims()).map_err(|_| BlobError::BadDims)?;
    Ok(header)
}

/// Section `a` of the payload (the last one for an out-of-range `a`), sections of `len`
/// bytes.
fn section<'p>(header: &Header, len: usize, payload: &'p [u8], a: usize) -> &'p [u8] {
    let a = a.min(usize::from(header.n_actors).saturating_sub(1));
    payload.get(a * len..(a + 1) * len).unwrap_or(&[])
}

/// The quantization parameters of one actor section `s`: scales finite and positive,
/// multipliers non-negative, shifts in [−31, 30], and every layer row's sums inside i32
/// ([`sums_fit`]).
fn check_actor(header: &Header, layout: &ActorLayout, s: &[u8]) -> Result<(), BlobError> {
    let d = header.dims();
    let s_in = rd_f32(s, prelude::S_IN);
    if !(s_in.is_finite() && s_in > 0.0 && (1.0 / s_in).is_finite()) {
        return Err(BlobError::BadQuantParams);
    }
    for i in 0..3 {
        if !rd_f32(s, prelude::KAPPA + 4 * i).is_finite() {
            return Err(BlobError::BadQuantParams);
        }
    }
    let l = layout;
    let (n_in, h, o) = (d.obs(), d.hidden, d.out());
    for (w, b, cols, rows) in [
        (l.w1, l.b1, n_in, h),
        (l.w2, l.b2, h, h),
        (l.w3, l.b3, h, o),
    ] {
        if !sums_fit(
            s.get(w..).unwrap_or(&[]),
            s.get(b..).unwrap_or(&[]),
            cols,
            rows,
        ) {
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

/// Whether every row r < `rows` of the int8 weights `w` (`cols` columns) with its bias `b[r]`
/// (i32 LE) keeps `b[r] + Σ_i w[r][i] x[i]` inside i32 for every int16 input x:
/// |b[r]| + 32768 Σ_i |w[r][i]| ≤ i32::MAX. Then the kernels' sums modulo 2³² are the true
/// sums, as the golden model computes them (and rows of at most 511 columns always fit the
/// weights' part).
pub(super) fn sums_fit(w: &[u8], b: &[u8], cols: usize, rows: usize) -> bool {
    let rows_w = w.chunks_exact(cols.max(1)).take(rows);
    let mut n = 0;
    for (row, bias) in rows_w.zip(b.chunks_exact(4)) {
        let l1: i64 = row
            .iter()
            .map(|&v| i64::from((v as i8).unsigned_abs()))
            .sum();
        let bound = i64::from(le_i32(bias)).abs() + 32768 * l1;
        if bound > i64::from(i32::MAX) {
            return false;
        }
        n += 1;
    }
    n == rows
}

/// One validated actor (int8 weights, int16 activations).
#[derive(Debug, Clone, Copy)]
pub struct QActor<'a> {
    dims: Dims,
    method: Method,
    net: NetLayout,
    s: &'a [u8],
}

/// Integer intermediates of one quantized forward pass (for golden-model comparison).
#[derive(Debug, Clone, PartialEq)]
pub struct QTrace {
    /// Quantized input.
    pub x: [i16; MAX_OBS],
    /// First hidden layer.
    pub h1: [i16; MAX_HIDDEN],
    /// Second hidden layer.
    pub h2: [i16; MAX_HIDDEN],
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
pub(super) fn le_i32(b: &[u8]) -> i32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(..4) {
        w.copy_from_slice(s);
    }
    i32::from_le_bytes(w)
}

/// One requantized hidden layer with ReLU:
/// out[o] = clamp(MBQM(b[o] + Σ w[o][i] x[i], M[o], s[o]), 0, 32767), with `bmq` holding the
/// biases, multipliers and shifts (i32 LE, `out.len()` each).
#[inline]
fn dense_relu(w: &[u8], bmq: &[u8], x: &[i16], out: &mut [i16], acc: &mut [i32]) {
    let h = out.len().min(acc.len());
    let acc = &mut acc[..h];
    let (b, rest) = bmq.split_at(bmq.len().min(4 * h));
    let (m, sh) = rest.split_at(rest.len().min(4 * h));
    // The kernel stores the sums and the bias joins them at requantization (the same value
    // modulo 2³²): copying the biases in first was a misaligned memcpy of 14 instructions per
    // word, and `acc` needs no clearing between layers.
    crate::kernel::matvec_i8(w, x, acc);
    for ((((o, &a), b), m), sh) in out
        .iter_mut()
        .zip(acc.iter())
        .zip(b.chunks_exact(4))
        .zip(m.chunks_exact(4))
        .zip(sh.chunks_exact(4))
    {
        let a = le_i32(b).wrapping_add(a);
        // The validator admits only m ≥ 0 and shifts in [−31, 30] (`check_actor`); ReLU: the
        // real value 0 is the integer 0 (symmetric activations).
        *o = requantize_relu(a, le_i32(m), le_i32(sh));
    }
}

impl QActor<'_> {
    /// The network and its section layout.
    pub fn net(&self) -> &NetLayout {
        &self.net
    }

    /// The quantized forward pass, writing the dequantized head output into `out` and
    /// returning the golden digest of its integer intermediates
    /// ([`crate::golden::trace_digest`] for an MLP, the set digest of [`Probe`]'s order for a
    /// GT-set network).
    pub fn forward_digest(&self, obs: &[f32], out: &mut [f32; MAX_OUT]) -> u32 {
        match &self.net {
            NetLayout::Mlp(_) => {
                let mut t = QTrace::default();
                self.forward_traced(obs, &mut t, out);
                crate::golden::trace_digest(&t, &self.dims)
            }
            NetLayout::Set(dims, layout) => {
                let mut probe = set::CrcProbe::default();
                self.set_section(dims, layout).forward(obs, &mut probe, out);
                probe.digest()
            }
        }
    }

    fn set_section(&self, dims: &SetDims, layout: &SetLayout) -> SetSection<'_> {
        SetSection {
            dims: *dims,
            layout: *layout,
            s: self.s,
        }
    }

    /// The quantized forward pass, recording the integer intermediates into `t`, and writing
    /// the dequantized head output into `out`. `t` is the MLP's trace: a GT-set actor writes
    /// `out` and leaves `t` as it was (its intermediates: [`QActor::forward_digest`]).
    pub fn forward_traced(&self, obs: &[f32], t: &mut QTrace, out: &mut [f32; MAX_OUT]) {
        let l = match &self.net {
            NetLayout::Mlp(l) => *l,
            NetLayout::Set(dims, layout) => {
                self.set_section(dims, layout)
                    .forward(obs, &mut set::NoProbe, out);
                return;
            }
        };
        let d = self.dims;
        let (n_in, h, o) = (
            d.obs().min(MAX_OBS),
            d.hidden.min(MAX_HIDDEN),
            d.out().min(MAX_OUT),
        );
        let s = self.s;
        let inv = 1.0 / rd_f32(s, prelude::S_IN);
        for (q, &x) in t.x[..n_in].iter_mut().zip(obs) {
            *q = quantize(x, inv);
        }
        let part = |a: usize, b: usize| s.get(a..b).unwrap_or(&[]);
        // One accumulator buffer for both hidden layers (the kernel overwrites it).
        let mut acc = [0i32; MAX_HIDDEN];
        dense_relu(
            part(l.w1, l.b1),
            part(l.b1, l.w2),
            &t.x[..n_in],
            &mut t.h1[..h],
            &mut acc,
        );
        dense_relu(
            part(l.w2, l.b2),
            part(l.b2, l.w3),
            &t.h1[..h],
            &mut t.h2[..h],
            &mut acc,
        );
        let w3 = part(l.w3, l.b3);
        let b3 = part(l.b3, l.deq3);
        let deq = part(l.deq3, l.len);
        let acc = &mut t.acc3[..o];
        crate::kernel::matvec_i8(w3, &t.h2[..h], acc);
        for (((logit, a), b), dq) in out
            .iter_mut()
            .zip(acc.iter_mut())
            .zip(b3.chunks_exact(4))
            .zip(deq.chunks_exact(4))
        {
            *a = le_i32(b).wrapping_add(*a);
            *logit = *a as f32 * f32::from_le_bytes([dq[0], dq[1], dq[2], dq[3]]);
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
    fn dims_for(&self, n_gt: usize) -> Option<Dims> {
        match &self.net {
            NetLayout::Mlp(_) => (self.dims.n_gt == n_gt).then_some(self.dims),
            NetLayout::Set(d, _) => d.for_gts(n_gt),
        }
    }
    fn kappa(&self) -> [f32; 3] {
        self.kappa_values()
    }
    fn uses_priors(&self) -> bool {
        self.method.uses_priors()
    }
    fn forward(&self, obs: &[f32], out: &mut [f32; MAX_OUT]) {
        match &self.net {
            NetLayout::Mlp(_) => {
                let mut t = QTrace::default();
                self.forward_traced(obs, &mut t, out);
            }
            NetLayout::Set(dims, layout) => {
                self.set_section(dims, layout)
                    .forward(obs, &mut set::NoProbe, out);
            }
        }
    }
}
