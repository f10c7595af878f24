//! The `GLD1` golden-vector format: one codec for its writer (`trainer golden`, on the host)
//! and its reader (the test firmware), so the two cannot drift apart. Little-endian:
//!
//! ```text
//! magic "GLD1" | version u16 = 4 | count u16
//! params: 19 × f32 (area, v_max, tau, d_safe, neighbor_radius, a_s, b_s, xi_los, xi_nlos,
//!         carrier, height_diff, tx_power_w, noise_w, gamma_th, aoi_th_lp, aoi_th_sp, e_init,
//!         gnss_sigma, gnss_k)
//!         q_max_lp u16, q_max_sp u16, minislots u16, n_int u16, intervals 8 × u16,
//!         collision u16 (0 paper, 1 reachable)
//! count × vector:
//!   id u8, n_neighbors u8, n_gt u16, x f32, y f32, energy f32,
//!   n_neighbors × (id u8, reserved u8, age_slots u16, x f32, y f32),
//!   n_gt × (x f32, y f32, aoi_lp f32, aoi_sp f32, q_lp u16, q_sp u16),
//!   expected: gt u16, mv u16, interval u16, reserved u16, digest u32
//! ```
//!
//! Version 1 (no `gnss_sigma`, neighbour id as u32) reads as σ = 0 and fresh reports: its
//! u32 id is the version-2 id with zero reserved byte and age. Versions 1 and 2 (no
//! `collision`) read as the paper's mask, the only one there was. Versions 1–3 (no `gnss_k`)
//! read as k = 3, the margins they were made with.
//!
//! The digest ([`digest`]) is the CRC-32 of the quantized input, both hidden layers (i16 LE)
//! and the head accumulators (i32 LE) of the quantized forward pass (blob format 3); for a GT-set
//! actor (format 4) it is the CRC-32 of the values its probe sees, in order (`crate::blob::Probe`:
//! each GT's x_k, h_k, e_k, then the context input, c, q, the dot products as i64 LE and the
//! head accumulators). Vectors carry their own K, so one file may mix any K ≤ K_max. The writer emits into any byte
//! sink (no allocation); the reader never panics: a short or inconsistent file reads as `None`.

use crate::blob::{crc32_update, QTrace};
use crate::channel::Channel;
use crate::config::MAX_INTERVALS;
use crate::decide::Decision;
use crate::mlp::Dims;
use crate::params::{CollisionRule, Params};
use crate::view::{GtStatus, LocalView, Neighbor};

/// File magic.
pub const MAGIC: [u8; 4] = *b"GLD1";
/// Format version written.
pub const VERSION: u16 = 4;

/// The CRC-32 of the quantized intermediates (see the module docs).
pub fn digest(x: &[i16], h1: &[i16], h2: &[i16], acc3: &[i32]) -> u32 {
    let mut crc = !0u32;
    for part in [x, h1, h2] {
        for &v in part {
            crc = crc32_update(crc, &v.to_le_bytes());
        }
    }
    for &a in acc3 {
        crc = crc32_update(crc, &a.to_le_bytes());
    }
    !crc
}

/// [`digest`] of a traced quantized forward pass of an actor of shape `d`.
pub fn trace_digest(t: &QTrace, d: &Dims) -> u32 {
    let take = |n: usize, len: usize| n.min(len);
    digest(
        t.x.get(..take(d.obs(), t.x.len())).unwrap_or(&[]),
        t.h1.get(..take(d.hidden, t.h1.len())).unwrap_or(&[]),
        t.h2.get(..take(d.hidden, t.h2.len())).unwrap_or(&[]),
        t.acc3.get(..take(d.out(), t.acc3.len())).unwrap_or(&[]),
    )
}

/// The file header: magic, version, vector count.
pub fn write_header(count: u16, out: &mut impl FnMut(&[u8])) {
    out(&MAGIC);
    out(&VERSION.to_le_bytes());
    out(&count.to_le_bytes());
}

/// The onboard parameters the vectors were made with.
pub fn write_params(p: &Params, out: &mut impl FnMut(&[u8])) {
    let c = &p.channel;
    for v in [
        p.area_m,
        p.v_max_mps,
        p.tau_s,
        p.d_safe_m,
        p.neighbor_radius_m,
        c.a_s,
        c.b_s,
        c.xi_los_db,
        c.xi_nlos_db,
        c.carrier_hz,
        c.height_diff_m,
        c.tx_power_w,
        c.noise_w,
        p.gamma_th,
        p.aoi_th_lp_s,
        p.aoi_th_sp_s,
        p.e_init_j,
        p.gnss_sigma_m,
        p.gnss_k,
    ] {
        out(&v.to_le_bytes());
    }
    for v in [
        p.q_max_lp,
        p.q_max_sp,
        p.minislots,
        p.intervals.len() as u16,
    ] {
        out(&v.to_le_bytes());
    }
    for i in 0..MAX_INTERVALS {
        out(&p.intervals.get(i).copied().unwrap_or(0).to_le_bytes());
    }
    out(&p.collision.code().to_le_bytes());
}

/// One vector: the view, then the expected decision and digest.
pub fn write_vector(view: &LocalView, d: &Decision, digest: u32, out: &mut impl FnMut(&[u8])) {
    out(&[view.id, view.neighbors.len() as u8]);
    out(&(view.gts.len() as u16).to_le_bytes());
    for v in [view.x, view.y, view.energy_j] {
        out(&v.to_le_bytes());
    }
    for n in &view.neighbors {
        out(&[n.id, 0]);
        out(&n.age_slots.to_le_bytes());
        out(&n.x.to_le_bytes());
        out(&n.y.to_le_bytes());
    }
    for g in &view.gts {
        for v in [g.x, g.y, g.aoi_lp_s, g.aoi_sp_s] {
            out(&v.to_le_bytes());
        }
        out(&g.q_lp.to_le_bytes());
        out(&g.q_sp.to_le_bytes());
    }
    for v in [d.gt as u16, d.mv as u16, d.interval as u16, 0] {
        out(&v.to_le_bytes());
    }
    out(&digest.to_le_bytes());
}

/// What a vector expects: the decision and the digest of the int8 intermediates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expected {
    /// The greedy decision.
    pub decision: Decision,
    /// [`digest`] of the int8 forward pass.
    pub digest: u32,
}

/// Reads a `GLD1` file front to back.
pub struct Reader<'a> {
    b: &'a [u8],
    at: usize,
    version: u16,
}

impl<'a> Reader<'a> {
    /// Starts at the beginning of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader {
            b: bytes,
            at: 0,
            version: VERSION,
        }
    }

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

    /// The header: the vector count, `None` for another magic or a version other than 1 or 2.
    pub fn header(&mut self) -> Option<u16> {
        if self.bytes::<4>()? != MAGIC {
            return None;
        }
        self.version = self.u16()?;
        if !(1..=VERSION).contains(&self.version) {
            return None;
        }
        self.u16()
    }

    /// The parameters.
    pub fn params(&mut self) -> Option<Params> {
        let mut f = [0.0f32; 19];
        let n = match self.version {
            1 => 17,
            2 | 3 => 18,
            _ => 19,
        };
        for v in f.iter_mut().take(n) {
            *v = self.f32()?;
        }
        let (q_max_lp, q_max_sp, minislots, n_int) =
            (self.u16()?, self.u16()?, self.u16()?, self.u16()?);
        let mut intervals = heapless::Vec::new();
        for i in 0..MAX_INTERVALS as u16 {
            let v = self.u16()?;
            if i < n_int {
                intervals.push(v).ok()?;
            }
        }
        let collision = if self.version >= 3 {
            CollisionRule::from_code(self.u16()?)?
        } else {
            CollisionRule::Paper
        };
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
            gnss_sigma_m: f[17],
            // Before version 4 the masks kept 3 σ (3 √2 σ for a neighbour).
            gnss_k: if self.version >= 4 { f[18] } else { 3.0 },
            collision,
            // The vectors test `decide`, which the monitor does not touch.
            monitor: crate::params::MonitorParams::OFF,
        })
    }

    /// The next vector's view into `v` (reused, so the caller keeps one `LocalView`), then its
    /// expectation.
    pub fn vector(&mut self, v: &mut LocalView) -> Option<Expected> {
        v.id = self.u8()?;
        let n_nb = self.u8()?;
        let n_gt = self.u16()?;
        v.x = self.f32()?;
        v.y = self.f32()?;
        v.energy_j = self.f32()?;
        v.neighbors.clear();
        v.gts.clear();
        for _ in 0..n_nb {
            let (id, _, age_slots) = (self.u8()?, self.u8()?, self.u16()?);
            let (x, y) = (self.f32()?, self.f32()?);
            v.neighbors
                .push(Neighbor {
                    id,
                    x,
                    y,
                    age_slots,
                })
                .ok()?;
        }
        for _ in 0..n_gt {
            let g = GtStatus {
                x: self.f32()?,
                y: self.f32()?,
                aoi_lp_s: self.f32()?,
                aoi_sp_s: self.f32()?,
                q_lp: self.u16()?,
                q_sp: self.u16()?,
            };
            v.gts.push(g).ok()?;
        }
        let (gt, mv, interval, _) = (self.u16()?, self.u16()?, self.u16()?, self.u16()?);
        Some(Expected {
            decision: Decision {
                gt: usize::from(gt),
                mv: usize::from(mv),
                interval: usize::from(interval),
            },
            digest: self.u32()?,
        })
    }
}

#[cfg(test)]
mod tests;
