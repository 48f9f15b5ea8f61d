//! Time of the maximum-likelihood smoothing spline on one long channel, and of 48 channels
//! one at a time and together (`smooth_splines`, lanes), on one thread (docs/PERFORMANCE.md).
//!
//!     cargo run --release -p filter --example spline_timing
//!
//! `KINECON_CHANNELS=<file>`: the 48 channels from a dump (frames × 48 little-endian f64)
//! instead of synthetic ones; `KINECON_LANES_ONLY=1`: only `smooth_splines`, 5 times.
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
    // 48 channels of different frequencies, phases and noise levels, m = 5, on one thread
    let chans: Vec<Vec<f64>> = match std::env::var("KINECON_CHANNELS") {
        Ok(p) => {
            let b = std::fs::read(p).expect("the channel dump");
            let v: Vec<f64> = b
                .chunks(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect();
            (0..48)
                .map(|c| v.iter().skip(c).step_by(48).copied().collect())
                .collect()
        }
        Err(_) => (0..48)
            .map(|c| {
                (0..n)
                    .map(|k| {
                        let t = k as f64 * dt;
                        let f = 0.5 + 0.05 * c as f64;
                        0.3 * (2.0 * std::f64::consts::PI * f * t + c as f64).sin()
                            + 0.001 * (1 + c % 4) as f64 * noise()
                    })
                    .collect()
            })
            .collect(),
    };
    let refs: Vec<&[f64]> = chans.iter().map(|v| v.as_slice()).collect();
    let st = filter::SplineSettings {
        order: 5,
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    pool.install(|| {
        if std::env::var("KINECON_LANES_ONLY").is_ok() {
            for _ in 0..5 {
                let t0 = std::time::Instant::now();
                let _ = filter::smooth_splines(&refs, dt, &st);
                println!("in lanes {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
            }
            return;
        }
        let t0 = std::time::Instant::now();
        let one: Vec<_> = refs
            .iter()
            .map(|c| filter::smooth_spline(c, dt, &st))
            .collect();
        let t1 = t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        let many = filter::smooth_splines(&refs, dt, &st);
        let t2 = t0.elapsed().as_secs_f64();
        assert_eq!(one, many);
        println!(
            "48 channels × {} samples, m = 5, 1 thread: one at a time {:.1} ms, together {:.1} ms",
            refs[0].len(),
            t1 * 1e3,
            t2 * 1e3
        );
    });
}
