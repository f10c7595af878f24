//! The unit tests' pseudo-random inputs: one xorshift32 stream (Marsaglia's 13, 17, 5), so
//! that every test draws its patterns the same way from its own seed.

/// A xorshift32 stream from `state` (nonzero): each call returns the next state.
pub(crate) fn xorshift(mut state: u32) -> impl FnMut() -> u32 {
    move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state
    }
}
