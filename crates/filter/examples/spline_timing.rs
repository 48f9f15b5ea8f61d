//! Time of the maximum-likelihood smoothing spline on one long channel (docs/PERFORMANCE.md).
//!
//!     cargo run --release -p filter --example spline_timing
fn main() {
    let n = 6001;
    let dt = 0.01;
    let mut s = 12345u64;
    let mut noise = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let y: Vec<f64> = (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            0.3 * (2.0 * std::f64::consts::PI * 0.9 * t).sin() + 0.003 * noise()
        })
        .collect();
    for order in [3, 5] {
        let st = filter::SplineSettings {
            order,
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let reps = 10;
        let mut ll = 0.0;
        for _ in 0..reps {
            ll = filter::smooth_spline(&y, dt, &st)
                .expect("smoothed")
                .log_lambda;
        }
        println!(
            "order {order}: {:.2} ms per 6001-sample channel (log10 λ {ll:.2})",
            t0.elapsed().as_secs_f64() * 1e3 / reps as f64
        );
    }
}
