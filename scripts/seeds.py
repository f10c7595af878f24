"""The trainer's seed streams, for scripts that fly a run's own episodes with host-sim."""

M = (1 << 64) - 1


def mix(z):
    """host_sim::rng::mix (SplitMix64's finalizer)."""
    z = (z + 0x9E3779B97F4A7C15) & M
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
    return z ^ (z >> 31)


def eval_seed(seed):
    """trainer::train::eval_seed: the run seed of the held-out evaluation episodes."""
    return mix(seed ^ 0xE7A15EED)
