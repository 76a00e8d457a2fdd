//! Shared by the unit tests: a seeded stream of uniform numbers (xorshift64), with no
//! dependency, so that the random geometric cases are the same on every run.

/// Uniform numbers on [lo, hi) from the xorshift64 stream of `seed` (non-zero).
pub(crate) fn uniform_stream(seed: u64) -> impl FnMut(f64, f64) -> f64 {
    let mut x = seed;
    move |lo, hi| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    }
}
