//! Traffic: the three GT types, the two-state MMPP per GT and Poisson arrivals on mini-slots
//! (paper Section III-A; SPEC §2).

use crate::rng::{uniform, Rng};
use serde::{Deserialize, Serialize};

/// The kind of a GT; it fixes its MMPP and packet mix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GtType {
    /// People in distress (LPs and SPs).
    People,
    /// Emergency responders (SPs only by default).
    Responder,
    /// Sensors (SPs only by default).
    Sensor,
}

impl GtType {
    /// All types in share order.
    pub const ALL: [GtType; 3] = [GtType::People, GtType::Responder, GtType::Sensor];

    /// The name used in traces: `people`, `responder`, `sensor`.
    pub fn as_str(self) -> &'static str {
        match self {
            GtType::People => "people",
            GtType::Responder => "responder",
            GtType::Sensor => "sensor",
        }
    }
}

/// MMPP parameters (λ^L, λ^H, β^LH, β^HL) and the LP probability of one GT type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mmpp {
    /// Arrival rate in the low state λ^L, packets/s.
    pub lambda_low: f64,
    /// Arrival rate in the high state λ^H, packets/s.
    pub lambda_high: f64,
    /// Rate of switching low → high β^LH, 1/s.
    pub beta_lh: f64,
    /// Rate of switching high → low β^HL, 1/s.
    pub beta_hl: f64,
    /// Probability that a packet is an LP.
    pub p_lp: f64,
}

impl Mmpp {
    /// Checks the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for (name, v) in [
            ("lambda_low", self.lambda_low),
            ("lambda_high", self.lambda_high),
            ("beta_lh", self.beta_lh),
            ("beta_hl", self.beta_hl),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((name, format!("must be finite and ≥ 0, got {v}")));
            }
        }
        if self.beta_lh + self.beta_hl <= 0.0 {
            return Err(("beta_lh", "beta_lh + beta_hl must be positive".into()));
        }
        if !(0.0..=1.0).contains(&self.p_lp) {
            return Err(("p_lp", format!("must be in [0, 1], got {}", self.p_lp)));
        }
        Ok(())
    }

    /// Stationary probability of the high state, β^LH / (β^LH + β^HL).
    pub fn stationary_high(&self) -> f64 {
        self.beta_lh / (self.beta_lh + self.beta_hl)
    }

    /// Stationary mean arrival rate, packets/s.
    pub fn mean_rate(&self) -> f64 {
        let h = self.stationary_high();
        h * self.lambda_high + (1.0 - h) * self.lambda_low
    }

    /// Probability of leaving the current state within one slot of length `tau_s`: the exact
    /// two-state CTMC value p = β_out/(β_out+β_back)·(1 − e^{−(β_out+β_back)τ}) (SPEC §2; the
    /// paper's βτ is its first-order form).
    pub fn switch_probability(&self, high: bool, tau_s: f64) -> f64 {
        let (out, back) = if high {
            (self.beta_hl, self.beta_lh)
        } else {
            (self.beta_lh, self.beta_hl)
        };
        let s = out + back;
        out / s * (1.0 - (-s * tau_s).exp())
    }

    /// Arrival rate λ_k(t) in the given state.
    pub fn rate(&self, high: bool) -> f64 {
        if high {
            self.lambda_high
        } else {
            self.lambda_low
        }
    }
}

/// Draws N ~ Poisson(mean). Knuth's multiplication method on chunks of mean ≤ 16 (a sum of
/// independent Poisson variables is Poisson), so it is exact for any mean and never
/// underflows.
pub fn poisson(rng: &mut Rng, mean: f64) -> u32 {
    poisson_with_limits(rng, knuth_limits(mean))
}

/// The limits e^{−chunk} of Knuth's method for `mean`, one per chunk of at most 16, in the
/// order [`poisson`] uses them (none for a mean that is not positive).
pub fn knuth_limits(mean: f64) -> impl Iterator<Item = f64> {
    let mut remaining = if mean > 0.0 { mean } else { 0.0 };
    std::iter::from_fn(move || {
        (remaining > 0.0).then(|| {
            let chunk = remaining.min(16.0);
            remaining -= chunk;
            (-chunk).exp()
        })
    })
}

/// [`poisson`] with its limits given ([`knuth_limits`], computed once for a mean drawn from
/// again and again): the same draws from `rng`, the same count.
pub fn poisson_with_limits(rng: &mut Rng, limits: impl IntoIterator<Item = f64>) -> u32 {
    let mut n = 0u32;
    for limit in limits {
        let mut p = uniform(rng);
        while p > limit {
            n += 1;
            p *= uniform(rng);
        }
    }
    n
}

/// What one slot of length τ draws from an MMPP, for each state (index: `high as usize`),
/// computed once: the exponentials are the same every slot.
#[derive(Debug, Clone, PartialEq)]
pub struct PerSlot {
    /// [`Mmpp::switch_probability`] in the low and the high state.
    pub switch: [f64; 2],
    /// [`knuth_limits`] of the slot's mean arrivals λτ in the low and the high state.
    pub limits: [Vec<f64>; 2],
}

impl Mmpp {
    /// [`PerSlot`] for slots of length `tau_s`.
    pub fn per_slot(&self, tau_s: f64) -> PerSlot {
        let state = |high: bool| knuth_limits(self.rate(high) * tau_s).collect();
        PerSlot {
            switch: [
                self.switch_probability(false, tau_s),
                self.switch_probability(true, tau_s),
            ],
            limits: [state(false), state(true)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn exact_switching_matches_first_order_for_small_rates() {
        let m = Mmpp {
            lambda_low: 0.3,
            lambda_high: 1.6,
            beta_lh: 0.1,
            beta_hl: 0.5,
            p_lp: 0.33,
        };
        // p_LH = 0.1/0.6·(1 − e^{−0.6}) = 0.0752; first order βτ = 0.1.
        assert!(
            (m.switch_probability(false, 1.0) - 0.1 / 0.6 * (1.0 - (-0.6f64).exp())).abs() < 1e-15
        );
        assert!((m.switch_probability(false, 1e-4) - 0.1e-4).abs() < 1e-8);
        assert!((m.stationary_high() - 1.0 / 6.0).abs() < 1e-15);
        // Sensors: β^LH τ = 5 > 1 — the exact form stays a probability.
        let s = Mmpp {
            lambda_low: 1.0,
            lambda_high: 5.0,
            beta_lh: 5.0,
            beta_hl: 0.0001,
            p_lp: 0.0,
        };
        let p = s.switch_probability(false, 1.0);
        assert!(p > 0.99 && p < 1.0);
    }

    /// The precomputed draws are the direct ones: the same probabilities, and the same counts
    /// from the same random stream (means with one chunk, several, an exact multiple of 16,
    /// zero and NaN).
    #[test]
    fn per_slot_draws_are_the_direct_draws() {
        for (low, high) in [(0.3, 1.6), (0.0, 40.0), (16.0, 32.0), (f64::NAN, 5.5)] {
            let m = Mmpp {
                lambda_low: low,
                lambda_high: high,
                beta_lh: 0.1,
                beta_hl: 0.5,
                p_lp: 0.5,
            };
            let tau = 1.0;
            let ps = m.per_slot(tau);
            for high in [false, true] {
                assert_eq!(ps.switch[high as usize], m.switch_probability(high, tau));
                let mean = m.rate(high) * tau;
                let chunks = if mean > 0.0 {
                    (mean / 16.0).ceil() as usize
                } else {
                    0
                };
                assert_eq!(ps.limits[high as usize].len(), chunks, "mean {mean}");
                let (mut a, mut b) = (
                    stream(3, 0, crate::rng::Purpose::Arrivals),
                    stream(3, 0, crate::rng::Purpose::Arrivals),
                );
                for _ in 0..2000 {
                    let direct = poisson(&mut a, mean);
                    let planned =
                        poisson_with_limits(&mut b, ps.limits[high as usize].iter().copied());
                    assert_eq!(direct, planned, "mean {mean}");
                }
                assert_eq!(uniform(&mut a), uniform(&mut b), "same draws consumed");
            }
        }
    }

    #[test]
    fn poisson_mean_and_variance() {
        let mut rng = stream(7, 0, crate::rng::Purpose::Arrivals);
        for mean in [0.3, 1.6, 5.0, 40.0] {
            let n = 20_000;
            let xs: Vec<f64> = (0..n).map(|_| f64::from(poisson(&mut rng, mean))).collect();
            let m = xs.iter().sum::<f64>() / n as f64;
            let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
            // 5 standard errors of the mean.
            assert!(
                (m - mean).abs() < 5.0 * (mean / n as f64).sqrt(),
                "mean {m} vs {mean}"
            );
            assert!((v / mean - 1.0).abs() < 0.1, "variance {v} vs {mean}");
        }
        assert_eq!(poisson(&mut rng, 0.0), 0);
        assert_eq!(poisson(&mut rng, f64::NAN), 0);
    }
}
