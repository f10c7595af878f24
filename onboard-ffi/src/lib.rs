//! A C ABI for the onboard runtime, for a PX4 or ArduPilot module or a C firmware: validate a
//! model blob that stays in the caller's memory, then decide one slot from a view the caller
//! fills, into a struct the caller owns. No allocation, no global state, every failure an
//! error code (`MHN_ERR_*`), never undefined behaviour for a null pointer, a count beyond
//! capacity, a corrupted blob or bad parameters.
//!
//! The header `include/onboard.h` is generated from this file by cbindgen and checked against
//! it (`tests/header.rs`). The call sequence:
//!
//! ```c
//! static struct MhnModel model;              // caller memory
//! struct MhnParams params; mhn_params_paper(&params); params.area_m = 1000.0f;
//! if (mhn_model_init(&model, blob, blob_len) != MHN_OK) { /* refuse the blob */ }
//! struct MhnView view = { .id = 0, .x_m = 750, .y_m = 500, .energy_j = 2e5f,
//!                  .n_neighbors = 1, .neighbors = nb, .n_gts = 20, .gts = gts };
//! struct MhnDecision d;
//! if (mhn_decide(&model, &params, &view, &d) == MHN_OK) { /* fly d.mv, serve d.gt */ }
//! ```
//!
//! `mhn_decide` is `onboard::decide::decide` with greedy selection: the network's decision,
//! without the liveness monitor (a module that wants it runs the rule prior on its own stall
//! rule, as `docs/integration.md` describes).
#![cfg_attr(target_os = "none", no_std)]

use onboard::blob::{BlobError, Method, QModel};
use onboard::decide::{decide, DecideError, GREEDY};
use onboard::mlp::Network;
use onboard::params::{CollisionRule, MonitorParams};
use onboard::view::{GtStatus, Neighbor};
use onboard::{LocalView, Params, MAX_GT, MAX_INTERVALS, MAX_OBS, MAX_OUT, MAX_UAV};

/// Success.
pub const MHN_OK: i32 = 0;
/// A required pointer was null.
pub const MHN_ERR_NULL: i32 = -1;
/// The model struct was never initialized by `mhn_model_init` (or its init failed).
pub const MHN_ERR_UNINITIALIZED: i32 = -2;
/// The blob is shorter than its header or its stated lengths.
pub const MHN_ERR_BLOB_TRUNCATED: i32 = -10;
/// The blob's magic bytes are wrong: not a model blob.
pub const MHN_ERR_BLOB_MAGIC: i32 = -11;
/// The blob's format version is not this runtime's.
pub const MHN_ERR_BLOB_VERSION: i32 = -12;
/// The blob's header does not decode.
pub const MHN_ERR_BLOB_HEADER: i32 = -13;
/// The blob was built for an observation layout this runtime does not read.
pub const MHN_ERR_BLOB_LAYOUT: i32 = -14;
/// The blob's dimensions exceed the runtime's capacity or are inconsistent.
pub const MHN_ERR_BLOB_DIMS: i32 = -15;
/// The blob's payload length does not match its dimensions.
pub const MHN_ERR_BLOB_LENGTH: i32 = -16;
/// The blob's CRC does not match: it is corrupted.
pub const MHN_ERR_BLOB_CRC: i32 = -17;
/// The blob's quantization parameters are out of range.
pub const MHN_ERR_BLOB_QUANT: i32 = -18;
/// The blob (format 4) holds a network kind this runtime does not know.
pub const MHN_ERR_BLOB_NET_KIND: i32 = -19;
/// A parameter is not finite and positive where it must be, or the interval set is bad, or
/// the GNSS margin leaves no room to move (`Params::check`).
pub const MHN_ERR_PARAMS: i32 = -20;
/// The view holds more neighbours (`MHN_MAX_UAV` − 1) or GTs (`MHN_MAX_GT`) than the runtime
/// holds.
pub const MHN_ERR_VIEW_TOO_LARGE: i32 = -30;
/// The view's GT count is not the model's K.
pub const MHN_ERR_GT_COUNT: i32 = -31;
/// The view holds more GTs than the model serves.
pub const MHN_ERR_TOO_MANY_GTS: i32 = -32;
/// The parameters' interval set is not the model's.
pub const MHN_ERR_INTERVALS: i32 = -33;

/// Largest swarm the runtime holds.
pub const MHN_MAX_UAV: usize = 8;
/// Most GTs a view holds.
pub const MHN_MAX_GT: usize = 128;
/// Most checkpoint intervals.
pub const MHN_MAX_INTERVALS: usize = 8;
/// 64-bit words of an [`MhnModel`]'s opaque storage.
pub const MHN_MODEL_WORDS: usize = 32;

// The header's numbers are the runtime's.
const _: () = assert!(MHN_MAX_UAV == MAX_UAV && MHN_MAX_GT == MAX_GT);
const _: () = assert!(MHN_MAX_INTERVALS == MAX_INTERVALS);

/// The mission's constants (the fields of `onboard::Params`, in the same units; start from
/// `mhn_params_paper` and set what the mission changes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MhnParams {
    /// Side of the square area, m.
    pub area_m: f32,
    /// Maximum flight speed, m/s.
    pub v_max_mps: f32,
    /// Slot length, s.
    pub tau_s: f32,
    /// Minimum inter-UAV distance d_safe, m.
    pub d_safe_m: f32,
    /// Neighbour radius, m (infinity: every other UAV).
    pub neighbor_radius_m: f32,
    /// LoS probability constant a_s.
    pub a_s: f32,
    /// LoS probability constant b_s.
    pub b_s: f32,
    /// Additional LoS loss, dB.
    pub xi_los_db: f32,
    /// Additional NLoS loss, dB.
    pub xi_nlos_db: f32,
    /// Carrier frequency, Hz.
    pub carrier_hz: f32,
    /// UAV height above the GTs, m.
    pub height_diff_m: f32,
    /// UAV transmit power, W.
    pub tx_power_w: f32,
    /// Noise power, W.
    pub noise_w: f32,
    /// SINR threshold, linear.
    pub gamma_th: f32,
    /// LP AoI threshold, s.
    pub aoi_th_lp_s: f32,
    /// SP AoI threshold, s.
    pub aoi_th_sp_s: f32,
    /// Initial energy, J.
    pub e_init_j: f32,
    /// GNSS error per axis, m (0: exact positions).
    pub gnss_sigma_m: f32,
    /// Standard deviations of GNSS margin, k(p) = sqrt(-2 ln p).
    pub gnss_k: f32,
    /// LP FIFO capacity.
    pub q_max_lp: u16,
    /// SP queue capacity of the interval prior.
    pub q_max_sp: u16,
    /// Mini-slots per slot.
    pub minislots: u16,
    /// Entries of `intervals` in use.
    pub n_intervals: u8,
    /// Trajectory mask: 1 the collision-free one (the default), 0 the paper's.
    pub collision: u8,
    /// Checkpoint intervals in mini-slots, ascending (first `n_intervals`).
    pub intervals: [u16; MHN_MAX_INTERVALS],
}

/// A neighbour's last report.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MhnNeighbor {
    /// Its UAV id.
    pub id: u8,
    /// Reserved, 0.
    pub reserved: u8,
    /// Slots since the report arrived (0: this slot).
    pub age_slots: u16,
    /// Its position, m.
    pub x_m: f32,
    /// Its position, m.
    pub y_m: f32,
}

/// One GT's status as this UAV knows it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MhnGt {
    /// Position, m.
    pub x_m: f32,
    /// Position, m.
    pub y_m: f32,
    /// LP age of information, s.
    pub aoi_lp_s: f32,
    /// SP age of information, s.
    pub aoi_sp_s: f32,
    /// Queued LP packets.
    pub q_lp: u16,
    /// Queued SP packets.
    pub q_sp: u16,
}

/// One UAV's local view at slot start; the arrays stay the caller's.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MhnView {
    /// This UAV's id.
    pub id: u8,
    /// Entries of `neighbors` (at most `MHN_MAX_UAV` − 1), ascending by id.
    pub n_neighbors: u8,
    /// Entries of `gts` (at most `MHN_MAX_GT`), by GT index.
    pub n_gts: u16,
    /// Own position, m.
    pub x_m: f32,
    /// Own position, m.
    pub y_m: f32,
    /// Remaining energy, J.
    pub energy_j: f32,
    /// `n_neighbors` reports (may be null when 0).
    pub neighbors: *const MhnNeighbor,
    /// `n_gts` GTs (may be null when 0).
    pub gts: *const MhnGt,
}

/// The slot's decision.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MhnDecision {
    /// GT to serve (K: none).
    pub gt: u16,
    /// Move: 0 hover, 1…8 the compass directions (`onboard::moves`).
    pub mv: u16,
    /// Index into the checkpoint intervals.
    pub interval: u16,
    /// That interval, mini-slots.
    pub interval_minislots: u16,
}

/// A model's shape, from its blob header.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MhnModelInfo {
    /// UAVs it was built for.
    pub n_uav: u16,
    /// GTs K of an MLP; the most GTs K_max a GT-set network serves (any K up to it).
    pub n_gt: u16,
    /// Hidden width (of a GT-set network: its context width).
    pub hidden: u16,
    /// Checkpoint intervals.
    pub n_intervals: u16,
    /// Actor sections (1: shared by every UAV).
    pub n_actors: u16,
    /// Observation layout (1, 2 or 3).
    pub obs_layout: u16,
    /// 0 MA-HEAD-Net, 1 MAPPO, 2 Fixed-Gate, 3 HAPPO.
    pub method: u16,
    /// 0 the paper's MLP (blob format 3), 1 the GT-set network (format 4).
    pub net_kind: u16,
}

/// A validated model: caller memory (static, or on the stack) that `mhn_model_init` fills and
/// nothing else writes; its fields are opaque. It refers to the blob, which must stay in place
/// and unchanged while the model is used.
#[repr(C)]
pub struct MhnModel {
    /// Set by `mhn_model_init` on success, cleared on failure.
    pub magic: u32,
    /// The validated model (u64 words, so that C aligns it as this crate needs).
    pub storage: [u64; MHN_MODEL_WORDS],
}

const MODEL_MAGIC: u32 = 0x4d48_4e31; // "MHN1"

type Model = QModel<&'static [u8]>;

// The storage holds one `Model`, aligned as a u64 is.
const _: () = assert!(core::mem::size_of::<Model>() <= 8 * MHN_MODEL_WORDS);
const _: () = assert!(core::mem::align_of::<Model>() <= core::mem::align_of::<u64>());

fn blob_code(e: BlobError) -> i32 {
    match e {
        BlobError::Truncated => MHN_ERR_BLOB_TRUNCATED,
        BlobError::BadMagic => MHN_ERR_BLOB_MAGIC,
        BlobError::UnsupportedVersion(_) => MHN_ERR_BLOB_VERSION,
        BlobError::BadHeader => MHN_ERR_BLOB_HEADER,
        BlobError::ObsLayoutMismatch(_) => MHN_ERR_BLOB_LAYOUT,
        BlobError::BadDims => MHN_ERR_BLOB_DIMS,
        BlobError::BadLength => MHN_ERR_BLOB_LENGTH,
        BlobError::BadCrc => MHN_ERR_BLOB_CRC,
        BlobError::BadQuantParams => MHN_ERR_BLOB_QUANT,
        BlobError::UnknownNetKind(_) => MHN_ERR_BLOB_NET_KIND,
        // K_max beyond MHN_MAX_GT: a dimension beyond capacity.
        BlobError::KMaxTooLarge(_) => MHN_ERR_BLOB_DIMS,
    }
}

fn decide_code(e: DecideError) -> i32 {
    match e {
        DecideError::GtCountMismatch => MHN_ERR_GT_COUNT,
        DecideError::TooManyGts => MHN_ERR_TOO_MANY_GTS,
        DecideError::IntervalCountMismatch => MHN_ERR_INTERVALS,
    }
}

/// The storage's `Model` slot (aligned as u64, enough for `Model`: asserted above).
fn slot(m: &MhnModel) -> *const Model {
    m.storage.as_ptr().cast::<Model>()
}

/// The model of an initialized `MhnModel`.
fn model_of(m: &MhnModel) -> Option<&Model> {
    if m.magic != MODEL_MAGIC {
        return None;
    }
    // SAFETY: the magic is written only by `mhn_model_init`, right after it wrote a valid
    // `Model` into the storage (size and alignment asserted above); a struct whose memory
    // holds the magic by accident is the caller's breach of the documented contract.
    #[allow(unsafe_code)]
    unsafe {
        Some(&*slot(m))
    }
}

/// Fills `out` with the paper's Table I in a 1000 m area, this runtime's defaults where the
/// paper names none (`onboard::Params::paper`). Returns `MHN_OK`, or `MHN_ERR_NULL`.
///
/// # Safety
/// `out` is null or points to writable memory for one `MhnParams`.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn mhn_params_paper(out: *mut MhnParams) -> i32 {
    // SAFETY: null checked here; otherwise valid for writes by the caller's contract.
    let Some(out) = (unsafe { out.as_mut() }) else {
        return MHN_ERR_NULL;
    };
    *out = to_c(&Params::paper());
    MHN_OK
}

fn to_c(p: &Params) -> MhnParams {
    let mut intervals = [0u16; MHN_MAX_INTERVALS];
    for (d, s) in intervals.iter_mut().zip(p.intervals.iter()) {
        *d = *s;
    }
    let c = &p.channel;
    MhnParams {
        area_m: p.area_m,
        v_max_mps: p.v_max_mps,
        tau_s: p.tau_s,
        d_safe_m: p.d_safe_m,
        neighbor_radius_m: p.neighbor_radius_m,
        a_s: c.a_s,
        b_s: c.b_s,
        xi_los_db: c.xi_los_db,
        xi_nlos_db: c.xi_nlos_db,
        carrier_hz: c.carrier_hz,
        height_diff_m: c.height_diff_m,
        tx_power_w: c.tx_power_w,
        noise_w: c.noise_w,
        gamma_th: p.gamma_th,
        aoi_th_lp_s: p.aoi_th_lp_s,
        aoi_th_sp_s: p.aoi_th_sp_s,
        e_init_j: p.e_init_j,
        gnss_sigma_m: p.gnss_sigma_m,
        gnss_k: p.gnss_k,
        q_max_lp: p.q_max_lp,
        q_max_sp: p.q_max_sp,
        minislots: p.minislots,
        n_intervals: p.intervals.len() as u8,
        collision: p.collision.code() as u8,
        intervals,
    }
}

/// `onboard::Params` from the C struct, checked (`Params::check`); the monitor off.
fn from_c(c: &MhnParams) -> Result<Params, i32> {
    let n = usize::from(c.n_intervals);
    let mut intervals = heapless::Vec::new();
    for &v in c.intervals.get(..n).ok_or(MHN_ERR_PARAMS)? {
        intervals.push(v).map_err(|_| MHN_ERR_PARAMS)?;
    }
    let mut channel = Params::paper().channel;
    channel.a_s = c.a_s;
    channel.b_s = c.b_s;
    channel.xi_los_db = c.xi_los_db;
    channel.xi_nlos_db = c.xi_nlos_db;
    channel.carrier_hz = c.carrier_hz;
    channel.height_diff_m = c.height_diff_m;
    channel.tx_power_w = c.tx_power_w;
    channel.noise_w = c.noise_w;
    let p = Params {
        area_m: c.area_m,
        v_max_mps: c.v_max_mps,
        tau_s: c.tau_s,
        d_safe_m: c.d_safe_m,
        neighbor_radius_m: c.neighbor_radius_m,
        channel,
        gamma_th: c.gamma_th,
        aoi_th_lp_s: c.aoi_th_lp_s,
        aoi_th_sp_s: c.aoi_th_sp_s,
        e_init_j: c.e_init_j,
        q_max_lp: c.q_max_lp,
        q_max_sp: c.q_max_sp,
        intervals,
        minislots: c.minislots,
        gnss_sigma_m: c.gnss_sigma_m,
        gnss_k: c.gnss_k,
        collision: CollisionRule::from_code(u16::from(c.collision)).ok_or(MHN_ERR_PARAMS)?,
        monitor: MonitorParams::OFF,
    };
    p.check().map_err(|_| MHN_ERR_PARAMS)?;
    Ok(p)
}

/// Validates the blob `blob[..len]` (magic, version, dimensions, CRC, quantization ranges)
/// and makes `model` refer to it. The blob must stay in place and unchanged while `model` is
/// used. On failure `model` is left uninitialized and the code says why (`MHN_ERR_BLOB_*`).
///
/// # Safety
/// `model` is null or points to writable memory for one `MhnModel`; `blob` is null or points
/// to `len` readable bytes that outlive every use of `model`.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn mhn_model_init(model: *mut MhnModel, blob: *const u8, len: usize) -> i32 {
    // SAFETY: null checked; otherwise valid for writes by the caller's contract.
    let Some(m) = (unsafe { model.as_mut() }) else {
        return MHN_ERR_NULL;
    };
    m.magic = 0;
    if blob.is_null() {
        return MHN_ERR_NULL;
    }
    // SAFETY: non-null, `len` readable bytes that outlive the model (the caller's contract,
    // which the 'static lifetime stands for).
    let bytes: &'static [u8] = unsafe { core::slice::from_raw_parts(blob, len) };
    match QModel::new(bytes) {
        Ok(q) => {
            // SAFETY: the slot is in bounds, 8-aligned and large enough (asserted above);
            // `write` does not read or drop what was there.
            unsafe { slot(m).cast_mut().write(q) };
            m.magic = MODEL_MAGIC;
            MHN_OK
        }
        Err(e) => blob_code(e),
    }
}

/// The shape of an initialized model into `info`.
///
/// # Safety
/// Each pointer is null or valid for one struct of its type.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn mhn_model_info(model: *const MhnModel, info: *mut MhnModelInfo) -> i32 {
    // SAFETY: null checked; otherwise valid by the caller's contract.
    let (Some(m), Some(info)) = (unsafe { model.as_ref() }, unsafe { info.as_mut() }) else {
        return MHN_ERR_NULL;
    };
    let Some(q) = model_of(m) else {
        return MHN_ERR_UNINITIALIZED;
    };
    let h = q.header();
    *info = MhnModelInfo {
        n_uav: u16::from(h.n_uav),
        n_gt: h.n_gt,
        hidden: h.hidden,
        n_intervals: u16::from(h.n_int),
        n_actors: u16::from(h.n_actors),
        obs_layout: h.obs_layout,
        method: match h.method {
            Method::MaHeadNet => 0,
            Method::Mappo => 1,
            Method::FixedGate => 2,
            Method::Happo => 3,
            Method::LstmMappo => 4,
        },
        net_kind: match q.net() {
            onboard::blob::NetLayout::Mlp(_) => 0,
            onboard::blob::NetLayout::Set(..) => 1,
        },
    };
    MHN_OK
}

/// Copies a C view into `onboard`'s, refusing counts beyond capacity and null arrays.
///
/// # Safety
/// `v.neighbors` and `v.gts` are null or point to `n_neighbors` / `n_gts` readable entries.
#[allow(unsafe_code)]
unsafe fn view_from_c(v: &MhnView, out: &mut LocalView) -> Result<(), i32> {
    let (n_nb, n_gt) = (usize::from(v.n_neighbors), usize::from(v.n_gts));
    if n_nb > MAX_UAV - 1 || n_gt > MAX_GT {
        return Err(MHN_ERR_VIEW_TOO_LARGE);
    }
    let slice = |p: *const u8, n: usize| !(n > 0 && p.is_null());
    if !slice(v.neighbors.cast(), n_nb) || !slice(v.gts.cast(), n_gt) {
        return Err(MHN_ERR_NULL);
    }
    *out = LocalView::new(v.id, v.x_m, v.y_m, v.energy_j);
    if n_nb > 0 {
        // SAFETY: non-null with `n_nb` entries (checked above and the caller's contract).
        let nbs = unsafe { core::slice::from_raw_parts(v.neighbors, n_nb) };
        for n in nbs {
            out.neighbors
                .push(Neighbor {
                    id: n.id,
                    x: n.x_m,
                    y: n.y_m,
                    age_slots: n.age_slots,
                })
                .map_err(|_| MHN_ERR_VIEW_TOO_LARGE)?;
        }
    }
    if n_gt > 0 {
        // SAFETY: as for the neighbours.
        let gts = unsafe { core::slice::from_raw_parts(v.gts, n_gt) };
        for g in gts {
            out.gts
                .push(GtStatus {
                    x: g.x_m,
                    y: g.y_m,
                    aoi_lp_s: g.aoi_lp_s,
                    aoi_sp_s: g.aoi_sp_s,
                    q_lp: g.q_lp,
                    q_sp: g.q_sp,
                })
                .map_err(|_| MHN_ERR_VIEW_TOO_LARGE)?;
        }
    }
    Ok(())
}

/// The common front of the decision calls: every pointer and struct checked.
///
/// # Safety
/// As [`mhn_decide`].
#[allow(unsafe_code)]
unsafe fn inputs<'m>(
    model: *const MhnModel,
    params: *const MhnParams,
    view: *const MhnView,
    local: &mut LocalView,
) -> Result<(&'m Model, Params), i32> {
    // SAFETY: null checked; otherwise valid by the caller's contract.
    let (Some(m), Some(p), Some(v)) = (
        unsafe { model.as_ref() },
        unsafe { params.as_ref() },
        unsafe { view.as_ref() },
    ) else {
        return Err(MHN_ERR_NULL);
    };
    let q = model_of(m).ok_or(MHN_ERR_UNINITIALIZED)?;
    let p = from_c(p)?;
    // SAFETY: the view's arrays by the caller's contract.
    unsafe { view_from_c(v, local)? };
    Ok((q, p))
}

/// Decides one slot: the actor that flies `view->id` on the view, greedy, into `out`.
/// Returns `MHN_OK` or the reason it could not (`out` then untouched): a null pointer, an
/// uninitialized model, bad parameters, a view beyond capacity or one that does not fit the
/// model. The caller then flies the safe action (hover).
///
/// # Safety
/// Each pointer is null or valid for one struct of its type; the view's arrays hold their
/// counts; the model's blob is still in place.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn mhn_decide(
    model: *const MhnModel,
    params: *const MhnParams,
    view: *const MhnView,
    out: *mut MhnDecision,
) -> i32 {
    let mut local = LocalView::new(0, 0.0, 0.0, 0.0);
    // SAFETY: forwarded contract.
    let (q, p) = match unsafe { inputs(model, params, view, &mut local) } {
        Ok(x) => x,
        Err(e) => return e,
    };
    // SAFETY: null checked; otherwise valid for writes.
    let Some(out) = (unsafe { out.as_mut() }) else {
        return MHN_ERR_NULL;
    };
    let actor = q.actor(usize::from(local.id));
    match decide(&actor, &local, &p, GREEDY) {
        Ok(o) => {
            let d = o.decision;
            *out = MhnDecision {
                gt: d.gt as u16,
                mv: d.mv as u16,
                interval: d.interval as u16,
                interval_minislots: p.intervals.get(d.interval).copied().unwrap_or(0),
            };
            MHN_OK
        }
        Err(e) => decide_code(e),
    }
}

/// The golden-vector digest of the quantized forward pass on this view
/// (`QActor::forward_digest`: for an MLP the CRC-32 of the quantized input, both hidden
/// layers and the head accumulators; for a GT-set network that of its probe's values), into
/// `digest`: what `trainer golden` records for each vector, so a
/// C port can check its integration bit for bit.
///
/// # Safety
/// As [`mhn_decide`].
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn mhn_forward_digest(
    model: *const MhnModel,
    params: *const MhnParams,
    view: *const MhnView,
    digest: *mut u32,
) -> i32 {
    let mut local = LocalView::new(0, 0.0, 0.0, 0.0);
    // SAFETY: forwarded contract.
    let (q, p) = match unsafe { inputs(model, params, view, &mut local) } {
        Ok(x) => x,
        Err(e) => return e,
    };
    // SAFETY: null checked; otherwise valid for writes.
    let Some(digest) = (unsafe { digest.as_mut() }) else {
        return MHN_ERR_NULL;
    };
    let actor = q.actor(usize::from(local.id));
    // An MLP serves exactly its K, a GT-set network any K up to its K_max.
    let Some(dims) = actor.dims_for(local.num_gts()) else {
        return if local.num_gts() > q.max_gts() {
            MHN_ERR_TOO_MANY_GTS
        } else {
            MHN_ERR_GT_COUNT
        };
    };
    let mut obs = [0.0f32; MAX_OBS];
    let n = onboard::obs::observe(&local, &p, dims.layout, dims.n_uav, &mut obs);
    let mut logits = [0.0f32; MAX_OUT];
    *digest = actor.forward_digest(obs.get(..n).unwrap_or(&[]), &mut logits);
    MHN_OK
}

/// Panics cannot happen on the target (every index is checked or bounded); if one survived
/// optimization, the link fails here, as the firmware's proof does.
#[cfg(target_os = "none")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "C" {
        fn onboard_panic_path_survived() -> !;
    }
    // SAFETY: never executes in a binary that links — the symbol does not exist.
    #[allow(unsafe_code)]
    unsafe {
        onboard_panic_path_survived()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every error code is distinct and negative; every blob error has its own.
    #[test]
    fn codes_are_distinct() {
        let codes = [
            MHN_ERR_NULL,
            MHN_ERR_UNINITIALIZED,
            MHN_ERR_BLOB_TRUNCATED,
            MHN_ERR_BLOB_MAGIC,
            MHN_ERR_BLOB_VERSION,
            MHN_ERR_BLOB_HEADER,
            MHN_ERR_BLOB_LAYOUT,
            MHN_ERR_BLOB_DIMS,
            MHN_ERR_BLOB_LENGTH,
            MHN_ERR_BLOB_CRC,
            MHN_ERR_BLOB_QUANT,
            MHN_ERR_BLOB_NET_KIND,
            MHN_ERR_PARAMS,
            MHN_ERR_VIEW_TOO_LARGE,
            MHN_ERR_GT_COUNT,
            MHN_ERR_TOO_MANY_GTS,
            MHN_ERR_INTERVALS,
        ];
        for (i, a) in codes.iter().enumerate() {
            assert!(*a < 0);
            assert!(codes[i + 1..].iter().all(|b| b != a), "{a} twice");
        }
        let blob = [
            BlobError::Truncated,
            BlobError::BadMagic,
            BlobError::UnsupportedVersion(9),
            BlobError::BadHeader,
            BlobError::ObsLayoutMismatch(9),
            BlobError::BadDims,
            BlobError::BadLength,
            BlobError::BadCrc,
            BlobError::BadQuantParams,
            BlobError::UnknownNetKind(2),
        ]
        .map(blob_code);
        assert_eq!(blob[..], codes[2..12]);
        assert_eq!(blob_code(BlobError::KMaxTooLarge(129)), MHN_ERR_BLOB_DIMS);
    }

    /// The paper's parameters go to C and back unchanged (the monitor, which `mhn_decide` does
    /// not run, off); a bad value is refused.
    #[test]
    fn params_round_trip() {
        let mut c = MhnParams {
            area_m: 0.0,
            ..to_c(&Params::paper())
        };
        // SAFETY: a valid pointer to one MhnParams.
        #[allow(unsafe_code)]
        let rc = unsafe { mhn_params_paper(&mut c) };
        assert_eq!(rc, MHN_OK);
        let want = Params {
            monitor: MonitorParams::OFF,
            ..Params::paper()
        };
        assert_eq!(from_c(&c), Ok(want));
        c.gnss_k = f32::NAN;
        assert_eq!(from_c(&c), Err(MHN_ERR_PARAMS));
    }
}
