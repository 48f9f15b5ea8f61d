//! Seeded Gaussian marker noise.

use crate::error::SynthError;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Adds independent Gaussian noise N(0, σ²) to every coordinate of every marker
/// (`markers[frame][marker]`, σ in the markers' unit). The draws come from
/// `StdRng::seed_from_u64(seed)` in the order frame, marker, x y z, so the same seed gives
/// the same data (it is not numpy's stream: the shared noisy file is not reproduced).
/// σ = 0 returns an exact copy. Missing (non-finite) coordinates stay missing.
pub fn add_noise(
    markers: &[Vec<[f64; 3]>],
    sigma: f64,
    seed: u64,
) -> Result<Vec<Vec<[f64; 3]>>, SynthError> {
    if !(sigma.is_finite() && sigma >= 0.0) {
        return Err(SynthError::InvalidNoise(sigma));
    }
    if sigma == 0.0 {
        return Ok(markers.to_vec());
    }
    let normal = Normal::new(0.0, sigma).map_err(|_| SynthError::InvalidNoise(sigma))?;
    let mut rng = StdRng::seed_from_u64(seed);
    Ok(markers
        .iter()
        .map(|frame| {
            frame
                .iter()
                .map(|p| {
                    let mut out = *p;
                    for x in &mut out {
                        *x += normal.sample(&mut rng);
                    }
                    out
                })
                .collect()
        })
        .collect())
}
