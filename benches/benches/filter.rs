//! filtfilt throughput: 48 channels × 100,000 samples, order-4 Butterworth at 6 Hz, 100 Hz
//! sampling, odd padding with SciPy's default padlen (15). The same data and filter are timed
//! in SciPy by `benches/scripts/filtfilt_scipy.py`; figures in docs/PERFORMANCE.md ("Filter").
//!
//! Also the maximum-likelihood smoothing spline (m = 5, the pipeline's) of 48 channels × 6001
//! samples: one channel at a time and `smooth_splines` (lanes, shared gain tables).
//!
//! Run: `cargo bench -p kinecon-benches --bench filter`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use filter::{
    butter_lowpass, filter_channels_parallel, filtfilt_into, filtfilt_lanes_into, FilterSettings,
    PadType, LANES,
};

const CHANNELS: usize = 48;
const SAMPLES: usize = 100_000;
const RATE: f64 = 100.0;

/// Deterministic test data, the same formula as the SciPy script:
/// `x_c(t) = sin(2π(0.5 + 0.1c)t) + 0.05 sin(2π·37t + c) + 0.01c`, `t = i / 100`.
fn data() -> Vec<Vec<f64>> {
    (0..CHANNELS)
        .map(|c| {
            (0..SAMPLES)
                .map(|i| {
                    let t = i as f64 / RATE;
                    let two_pi = 2.0 * std::f64::consts::PI;
                    (two_pi * (0.5 + 0.1 * c as f64) * t).sin()
                        + 0.05 * (two_pi * 37.0 * t + c as f64).sin()
                        + 0.01 * c as f64
                })
                .collect()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let x = data();
    let f = butter_lowpass(4, 6.0, RATE).expect("valid design");
    let settings = FilterSettings::default(); // order 4, 6 Hz, odd, SciPy padlen
    let mut group = c.benchmark_group("filtfilt_48x100k");
    group.throughput(Throughput::Elements((CHANNELS * SAMPLES) as u64));
    group.sample_size(20);

    group.bench_function("single_thread", |b| {
        let mut bufs: Vec<Vec<f64>> = vec![Vec::new(); CHANNELS];
        b.iter(|| {
            for (ch, out) in x.iter().zip(bufs.iter_mut()) {
                filtfilt_into(&f, ch, PadType::Odd, None, out).expect("ok");
            }
            black_box(&bufs);
        })
    });

    group.bench_function("single_thread_lanes", |b| {
        let mut bufs: Vec<[Vec<f64>; LANES]> =
            (0..CHANNELS / LANES).map(|_| Default::default()).collect();
        b.iter(|| {
            for (group, outs) in x.chunks(LANES).zip(bufs.iter_mut()) {
                let refs: [&[f64]; LANES] = std::array::from_fn(|l| group[l].as_slice());
                filtfilt_lanes_into(&f, refs, PadType::Odd, None, outs).expect("ok");
            }
            black_box(&bufs);
        })
    });

    group.bench_function("parallel_channels", |b| {
        b.iter(|| black_box(filter_channels_parallel(&x, RATE, &settings).expect("ok")))
    });
    group.finish();
}

/// 48 channels × 6001 samples at 100 Hz like the measured coordinates of a 60 s trial: slow
/// motions of different frequencies and amplitudes with 1–4 mm of noise, and (as for points
/// and axes that do not move) 8 channels of noise about a constant.
fn spline_data() -> Vec<Vec<f64>> {
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut noise = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..CHANNELS)
        .map(|c| {
            (0..6001)
                .map(|i| {
                    let t = i as f64 / RATE;
                    let motion = if c % 6 == 5 {
                        0.0
                    } else {
                        0.3 * (2.0 * std::f64::consts::PI * (0.3 + 0.04 * c as f64) * t + c as f64)
                            .sin()
                    };
                    0.1 * c as f64 + motion + 0.001 * (1 + c % 4) as f64 * noise()
                })
                .collect()
        })
        .collect()
}

fn bench_spline(c: &mut Criterion) {
    let x = spline_data();
    let refs: Vec<&[f64]> = x.iter().map(|v| v.as_slice()).collect();
    let st = filter::SplineSettings {
        order: 5,
        ..Default::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool");
    let mut group = c.benchmark_group("spline_48x6001");
    group.sample_size(10);
    group.bench_function("one_at_a_time_1_thread", |b| {
        b.iter(|| {
            black_box(
                refs.iter()
                    .map(|y| filter::smooth_spline(y, 0.01, &st))
                    .collect::<Vec<_>>(),
            )
        })
    });
    group.bench_function("smooth_splines_1_thread", |b| {
        b.iter(|| one.install(|| black_box(filter::smooth_splines(&refs, 0.01, &st))))
    });
    group.bench_function("smooth_splines_parallel", |b| {
        b.iter(|| black_box(filter::smooth_splines(&refs, 0.01, &st)))
    });
    group.finish();
}

criterion_group!(benches, bench, bench_spline);
criterion_main!(benches);
