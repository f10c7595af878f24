//! Step 5 of SPEC §3, the mini-slots: checkpoints every L_int mini-slots, one SP per
//! checkpoint, LP segments coded separately (`eq:tau_required`, `eq:SentBits`,
//! `eq:HPSP_AoI`, `eq:LTS_AoI`), on the realized SINR of slot-start positions.

use super::state::{Flight, Lp, Segment, Sp};
use super::Env;
use crate::fbl::{segment_bits_at, sp_minislots, sp_time_at};
use crate::rng::uniform;
use onboard::channel::horizontal_distance;

impl Env {
    /// Realized gain G_{u,k} at slot-start positions, computed on first use in a slot (most
    /// pairs are never needed: only links of transmitting UAVs to GTs they serve).
    pub(super) fn gain_at(&mut self, u: usize, k: usize) -> f64 {
        let i = u * self.gts.len() + k;
        let g = self.gain[i];
        if !g.is_nan() {
            return g;
        }
        let (uav, gt) = (&self.uavs[u], &self.gts[k]);
        let g = self.ch.gain(horizontal_distance(uav.x, uav.y, gt.x, gt.y));
        self.gain[i] = g;
        g
    }

    /// Realized SINR of link u → k: interference from every other UAV with a scheduled GT.
    pub(super) fn realized_sinr(&mut self, u: usize, k: usize) -> f64 {
        let p = self.ch.tx_power_w;
        let mut interference = 0.0;
        for j in 0..self.service.len() {
            if j != u && self.service[j].sched.is_some() {
                interference += p * self.gain_at(j, k);
            }
        }
        let signal = p * self.gain_at(u, k);
        self.ch.sinr(signal, interference)
    }

    /// Step 5 of SPEC §3 for every UAV with a scheduled GT; returns delivered [LP, SP].
    pub(super) fn serve_minislots(&mut self, slot_start: f64) -> [u32; 2] {
        let l_total = self.minislots;
        let tau_mini = self.sc.tau_mini_s;
        let eps = self.sc.eps_target;
        let w = self.sc.bandwidth_hz;
        let q_max = usize::from(self.sc.q_max_lp);
        let overhead = self.sc.overhead_rho;
        let mut delivered = [0u32; 2];
        let mut next_arrival = 0usize;
        let mut pending_count = self.sp_pending.iter().filter(|&&p| p).count();
        let n_uav = self.service.len();
        // Only boundaries with an event change anything (a completion, an arrival, a
        // checkpoint): the loop jumps from one to the next, the same steps in the same order
        // as visiting every mini-slot.
        // With a one-mini-slot checkpoint interval every boundary has an event: step by one.
        let dense = self
            .service
            .iter()
            .any(|s| s.sched.is_some() && s.interval <= 1);
        let mut l = 0usize;
        loop {
            // (a) Completions at mini-slot boundary l: SPs, then LP segments.
            for u in 0..n_uav {
                if let Some(f) = self.service[u].flight.filter(|f| f.end == l) {
                    self.service[u].flight = None;
                    self.sp_in_flight[f.gt] = false;
                    let ok = uniform(&mut self.rng_decoding) >= eps;
                    let g = &mut self.gts[f.gt];
                    if ok {
                        // eq:HPSP_AoI: Δ^SP ← T_end − g, i.e. g* ← g.
                        g.g_sp = f.sp.g;
                        self.sp_key[f.gt] = -f.sp.g;
                        delivered[1] += 1;
                        self.service[u].sp_served.push(f.gt);
                    } else if g.sp.is_none() {
                        // A failed SP stays buffered unless a newer one overwrote it.
                        g.sp = Some(f.sp);
                        self.sp_pending[f.gt] = true;
                        pending_count += 1;
                    }
                }
            }
            for u in 0..n_uav {
                let s = &mut self.service[u];
                if let (Some(seg), Some(k)) = (s.seg.filter(|s| s.end == l), s.sched) {
                    s.seg = None;
                    if uniform(&mut self.rng_decoding) >= eps {
                        s.lp_bits += seg.bits;
                        let g = &mut self.gts[k];
                        // eq:SentBits; the LP is complete when B^sent ≥ D^LP (surplus dropped).
                        g.lp_sent_bits += seg.bits;
                        if let Some(head) = g.lp.front() {
                            if g.lp_sent_bits >= head.bits {
                                // eq:LTS_AoI: Δ^LP ← T_curr − g.
                                g.g_lp = head.g;
                                g.lp.pop_front();
                                g.lp_sent_bits = 0.0;
                                delivered[0] += 1;
                            }
                        }
                    }
                }
            }
            if l == l_total {
                break;
            }
            // (b) Arrivals at mini-slot l.
            while let Some(a) = self
                .arrivals
                .get(next_arrival)
                .filter(|a| a.minislot as usize == l)
            {
                next_arrival += 1;
                let gt = a.gt as usize;
                let g = &mut self.gts[gt];
                let gen = slot_start_plus(slot_start, l, tau_mini);
                if a.lp {
                    if g.lp.len() < q_max {
                        g.lp.push_back(Lp {
                            g: gen,
                            bits: a.bits,
                        });
                    }
                } else {
                    if g.sp.is_none() {
                        pending_count += 1;
                    }
                    g.sp = Some(Sp {
                        g: gen,
                        bits: a.bits,
                    });
                    self.sp_pending[gt] = true;
                }
            }
            // (c) Checkpoints at mini-slot l, in UAV id order.
            for u in 0..n_uav {
                let s = &self.service[u];
                let Some(sched) = s.sched else { continue };
                if s.next_cp != l {
                    continue;
                }
                let interval = s.interval;
                let end = (l + interval).min(l_total);
                let mut sp_len = 0usize;
                if pending_count > 0 {
                    let choice = onboard::checkpoint::choose_sp_among(
                        Some(sched),
                        &self.covered[u],
                        &self.sp_pending,
                        &self.sp_key,
                        &self.sp_in_flight,
                    );
                    if let Some(k) = choice {
                        let sp = self.gts[k].sp.unwrap_or(Sp { g: 0.0, bits: 0.0 });
                        let gamma = self.realized_sinr(u, k);
                        let cap = self.capacity[u].memo(gamma);
                        let need =
                            sp_minislots(sp_time_at(&cap, sp.bits, w, self.q_inv_eps), tau_mini)
                                as usize;
                        // An SP that cannot finish inside this interval is not started.
                        if need <= end - l {
                            self.gts[k].sp = None;
                            self.sp_pending[k] = false;
                            pending_count -= 1;
                            self.sp_in_flight[k] = true;
                            self.service[u].flight = Some(Flight {
                                gt: k,
                                end: l + need,
                                sp,
                            });
                            sp_len = need;
                        }
                    }
                }
                let seg_s =
                    (end - l - sp_len) as f64 * tau_mini - overhead * interval as f64 * tau_mini;
                let s = &mut self.service[u];
                s.next_cp = end;
                if seg_s > 0.0 && !self.gts[sched].lp.is_empty() {
                    let gamma = self.realized_sinr(u, sched);
                    let cap = self.capacity[u].memo(gamma);
                    let bits = segment_bits_at(&cap, seg_s, w, self.q_inv_eps);
                    self.service[u].seg = Some(Segment { end, bits });
                }
            }
            l = if dense {
                l + 1
            } else {
                self.next_event(l, next_arrival, l_total)
            };
        }
        delivered
    }

    /// The first mini-slot boundary after `l` with an event: a flight or LP segment ending, a
    /// checkpoint of a scheduled UAV, the next arrival (`arrivals[next_arrival]`), or the
    /// slot's end `l_total`.
    fn next_event(&self, l: usize, next_arrival: usize, l_total: usize) -> usize {
        let mut next = l_total;
        if let Some(a) = self.arrivals.get(next_arrival) {
            next = next.min(a.minislot as usize);
        }
        for s in &self.service {
            let cp = s.sched.map(|_| s.next_cp);
            for m in [s.flight.map(|f| f.end), s.seg.map(|g| g.end), cp]
                .into_iter()
                .flatten()
            {
                if m > l && m < next {
                    // Nothing can come sooner than the next boundary.
                    if m == l + 1 {
                        return m;
                    }
                    next = m;
                }
            }
        }
        next.max(l + 1)
    }
}

/// (t − 1)τ + l τ_mini.
#[inline]
fn slot_start_plus(slot_start: f64, l: usize, tau_mini: f64) -> f64 {
    slot_start + l as f64 * tau_mini
}
