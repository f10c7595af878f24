//! Seeded randomness: one independent ChaCha8 stream per purpose (SPEC §3), so a change in one
//! purpose's draws never shifts another's, and the same seed gives the same trace on any
//! machine and thread count.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// The generator used everywhere in the simulator.
pub type Rng = ChaCha8Rng;

/// What a stream is for. The discriminant is the ChaCha stream id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// GT positions and types (seeded by the scenario's `layout_seed`, or by the episode's seed
    /// for random layouts).
    Layout = 1,
    /// MMPP state switching.
    Mmpp = 2,
    /// Arrival counts, mini-slots, classes and sizes.
    Arrivals = 3,
    /// Decoding outcomes (success with probability 1 − ε).
    Decoding = 4,
    /// Stochastic policy decisions.
    Policy = 5,
    /// Fault events: UAV losses, GNSS errors, report deliveries (drawn only when on).
    Faults = 6,
}

/// SplitMix64 finalizer: a bijective mixer for seeds.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of episode `episode` of a run seeded with `run_seed`.
pub fn episode_seed(run_seed: u64, episode: u64) -> u64 {
    mix(run_seed ^ mix(episode))
}

/// The stream for `purpose` under `seed`; `sub` separates further (e.g. per UAV).
pub fn stream(seed: u64, sub: u64, purpose: Purpose) -> Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed ^ mix(sub)));
    rng.set_stream(purpose as u64);
    rng
}

/// Uniform in [0, 1) with 53 random bits.
#[inline]
pub fn uniform(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal draw: Box–Muller on two uniforms (the GNSS errors of the fault model and
/// the trainer's orthogonal initialisation).
pub fn gaussian(rng: &mut impl RngCore) -> f64 {
    let u1 = uniform(rng).max(f64::MIN_POSITIVE);
    let u2 = uniform(rng);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Uniform integer in 0..n (n > 0), by Lemire's multiply-shift with rejection (unbiased).
#[inline]
pub fn below(rng: &mut impl RngCore, n: u32) -> u32 {
    debug_assert!(n > 0);
    let n = n.max(1);
    loop {
        let m = u64::from(rng.next_u32()) * u64::from(n);
        let low = m as u32;
        if low >= n || low >= n.wrapping_neg() % n {
            return (m >> 32) as u32;
        }
    }
}
