//! Seeded test data without a dependency.

/// A seeded source of uniform numbers in [−0.5, 0.5) (xorshift64: x ^= x << 13,
/// x ^= x >> 7, x ^= x << 17; the top 53 bits as the fraction). `seed` must not be 0.
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}
