//! Steps 2–3 of SPEC §3: every UAV's local view from the state at slot start, and its masks
//! as `onboard` computes them.

use super::Env;
use onboard::channel::horizontal_distance;
use onboard::mask::{self, Transmitter, Transmitter::Own};
use onboard::view::{GtStatus, Neighbor};

/// The relative rounding of the mask's f32 neighbour margin that [`Env::build_views`] allows
/// when it judges whether a bound held: 2⁻²².
const MARGIN_ROUNDING: f64 = 1.0 / 4_194_304.0;

impl Env {
    /// Fills `self.views` from the state at slot start (time `now`).
    pub(super) fn build_views(&mut self, now: f64) {
        let radius = self.sc.neighbor_radius_m.unwrap_or(f64::INFINITY);
        let degraded = self.degraded_views();
        let timeout = self.sc.faults.loss_timeout_slots;
        let n = self.uavs.len();
        let t = self.t + 1;
        // Whether each ordered pair's bound held (`Env::bounds`), for the faults' accounting.
        let track = degraded || self.uavs.iter().any(|a| a.lost);
        self.bounds.clear();
        self.bounds.resize(n * n, true);
        self.own_bounds.clear();
        self.own_bounds.resize(n, true);
        self.starts.clear();
        self.starts.extend(self.uavs.iter().map(|a| (a.x, a.y)));
        for (u, view) in self.views.iter_mut().enumerate() {
            let me = self.uavs[u];
            let (bx, by) = (me.x + me.gnss_err.0, me.y + me.gnss_err.1);
            view.id = u as u8;
            view.x = bx as f32;
            view.y = by as f32;
            view.energy_j = me.energy_j as f32;
            view.neighbors.clear();
            // The own bound (each axis's error within k σ) keeps the area box and the
            // simulator's clamp within the mask's budget (`Env::own_bounds`).
            let own = f64::from(mask::own_margin_m(&self.params));
            let own_slack = own * MARGIN_ROUNDING + 1e-9;
            self.own_bounds[u] = me.lost
                || !track
                || (me.gnss_err.0.abs() <= own + own_slack
                    && me.gnss_err.1.abs() <= own + own_slack);
            for (j, other) in self.uavs.iter().enumerate() {
                // Range is physics (true positions); a landed UAV has left the airspace.
                if j == u
                    || other.landed(t, timeout)
                    || horizontal_distance(me.x, me.y, other.x, other.y) > radius
                {
                    continue;
                }
                let (x, y, age) = if degraded {
                    let r = self.reports[u * n + j];
                    (r.x, r.y, t.saturating_sub(r.slot))
                } else if other.lost {
                    let r = other.sent;
                    (r.x, r.y, t.saturating_sub(r.slot))
                } else {
                    (other.x, other.y, 0)
                };
                // A neighbour silent for longer than the loss timeout is dropped (and its
                // bound fails while it is still in the air). A lost UAV flies nothing, so
                // its own view's bounds do not count.
                if age > timeout {
                    self.bounds[u * n + j] = me.lost;
                    continue;
                }
                let nb = Neighbor {
                    id: j as u8,
                    x: x as f32,
                    y: y as f32,
                    age_slots: u16::try_from(age).unwrap_or(u16::MAX),
                };
                if track && !me.lost {
                    // The true offset against the believed one (f64, before the view's f32
                    // rounding, which the mask's ε covers): within the neighbour's margin?
                    // The margin is the mask's f32 value, at most four f32 roundings
                    // (relative 2⁻²⁴ each) from the exact k √2 σ + V τ · age: the slack
                    // 2⁻²² of it counts an error exactly on the margin as held.
                    let (ex, ey) = ((me.x - other.x) - (bx - x), (me.y - other.y) - (by - y));
                    let margin = f64::from(mask::neighbor_margin_m(&self.params, &nb));
                    let slack = margin * MARGIN_ROUNDING + 1e-9;
                    self.bounds[u * n + j] = (ex * ex + ey * ey).sqrt() <= margin + slack;
                }
                // Capacity U − 1 ≤ MAX_UAV − 1 is checked by Scenario::validate.
                let _ = view.neighbors.push(nb);
            }
            view.gts.clear();
            for g in &self.gts {
                let status = GtStatus {
                    x: g.x as f32,
                    y: g.y as f32,
                    aoi_lp_s: if g.lp_tracked {
                        (now - g.g_lp) as f32
                    } else {
                        0.0
                    },
                    aoi_sp_s: if g.sp_tracked {
                        (now - g.g_sp) as f32
                    } else {
                        0.0
                    },
                    q_lp: g.lp.len() as u16,
                    q_sp: u16::from(g.sp.is_some()),
                };
                let _ = view.gts.push(status);
            }
        }
    }

    /// Every UAV's masks, as `mask::compute` of its view gives them, with each UAV–GT received
    /// power computed once: a neighbour in a view is another UAV at the position that UAV's
    /// own view holds (same f32 values), so its power at a GT is the one already in the table.
    /// A view whose neighbour positions differ from the owners' (stale reports) computes its
    /// own.
    pub(super) fn compute_masks(&mut self) {
        let k_total = self.gts.len();
        self.power.clear();
        let ch = &self.params.channel;
        for v in &self.views {
            // `mask::received_power(v, params, Own, k)` for every k, eight GTs at a time
            // through the lane version of the channel (the same bits, vectorized).
            let gts = &v.gts[..v.gts.len().min(k_total)];
            let mut groups = gts.chunks_exact(8);
            for g in groups.by_ref() {
                let r: [f32; 8] =
                    core::array::from_fn(|i| horizontal_distance(v.x, v.y, g[i].x, g[i].y));
                self.power.extend(ch.received_w_each(r));
            }
            for g in groups.remainder() {
                let r = horizontal_distance(v.x, v.y, g.x, g.y);
                self.power.push(ch.received_w(r));
            }
            self.power.extend((gts.len()..k_total).map(|_| 0.0));
        }
        self.masks.clear();
        let exact = self.params.gnss_sigma_m == 0.0;
        for (u, v) in self.views.iter().enumerate() {
            let shared = exact
                && v.neighbors.iter().all(|n| {
                    n.age_slots == 0
                        && self.views.get(usize::from(n.id)).is_some_and(|o| {
                            o.x.to_bits() == n.x.to_bits() && o.y.to_bits() == n.y.to_bits()
                        })
                });
            let m = if shared {
                let power = &self.power;
                mask::compute_with_powers(v, &self.params, |tx, k| {
                    let j = match tx {
                        Own => u,
                        Transmitter::Neighbor(i) => v.neighbors.get(i).map_or(u, |n| n.id.into()),
                    };
                    power[j * k_total + k]
                })
            } else {
                mask::compute(v, &self.params)
            };
            self.masks.push(m);
        }
        // Covered GTs by index, for the checkpoints of the slot.
        self.covered.resize_with(self.views.len(), Vec::new);
        for (ids, m) in self.covered.iter_mut().zip(&self.masks) {
            ids.clear();
            ids.extend((0..k_total).filter(|&k| m.covered(k)));
        }
    }
}
