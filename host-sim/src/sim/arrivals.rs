//! Step 1 of SPEC §3: the MMPP states switch and the slot's arrivals are drawn, each with the
//! mini-slot it arrives in.

use super::state::Arrival;
use super::Env;
use crate::rng::{below, uniform};
use crate::traffic::poisson_with_limits;

impl Env {
    /// Draws the slot's MMPP switches and arrivals (sorted by mini-slot, then GT).
    pub(super) fn draw_traffic(&mut self) -> [u32; 2] {
        self.drawn.clear();
        for g in &mut self.gts {
            if uniform(&mut self.rng_mmpp) < g.per_slot.switch[usize::from(g.high)] {
                g.high = !g.high;
            }
        }
        let l = self.minislots as u32;
        for (i, g) in self.gts.iter().enumerate() {
            let limits = g.per_slot.limits[usize::from(g.high)].iter().copied();
            let n = poisson_with_limits(&mut self.rng_arrivals, limits);
            for _ in 0..n {
                let minislot = below(&mut self.rng_arrivals, l);
                let lp = uniform(&mut self.rng_arrivals) < g.mmpp.p_lp;
                let (lo, hi) = if lp {
                    (self.sc.lp_bits_min, self.sc.lp_bits_max)
                } else {
                    (self.sc.sp_bits_min, self.sc.sp_bits_max)
                };
                let bits = lo + (hi - lo) * uniform(&mut self.rng_arrivals);
                self.drawn.push(Arrival {
                    minislot,
                    gt: i as u32,
                    lp,
                    bits,
                });
            }
        }
        // Drawn GT by GT, so ordering by mini-slot alone, stably, orders by (mini-slot, GT):
        // a counting sort over the slot's mini-slots.
        self.per_minislot.clear();
        self.per_minislot.resize(l as usize + 1, 0);
        for a in &self.drawn {
            self.per_minislot[a.minislot as usize + 1] += 1;
        }
        for m in 1..self.per_minislot.len() {
            self.per_minislot[m] += self.per_minislot[m - 1];
        }
        // Same length as drawn; every entry is overwritten below.
        self.arrivals.clear();
        self.arrivals.extend_from_slice(&self.drawn);
        for a in &self.drawn {
            let at = &mut self.per_minislot[a.minislot as usize];
            self.arrivals[*at as usize] = *a;
            *at += 1;
        }
        debug_assert!(self
            .arrivals
            .windows(2)
            .all(|w| (w[0].minislot, w[0].gt) <= (w[1].minislot, w[1].gt)));
        let lps = self.arrivals.iter().filter(|a| a.lp).count() as u32;
        [lps, self.arrivals.len() as u32 - lps]
    }
}
