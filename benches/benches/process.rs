//! A whole trial through the pipeline (`pipeline::process`, the method behind
//! `kinecon process`): 10,000 frames (100 s at 100 Hz) of the four-DOF mechanism with
//! σ = 3 mm marker noise and the tip force, default settings (IK projection in the markers
//! metric, smoothing spline, final position + rate projection, inverse dynamics of the
//! corrected and the filtered-only kinematics) and the paper's pipeline (Butterworth 6 Hz,
//! identity metric), serial (a one-thread rayon pool) and parallel (the global pool).
//!
//! Run: `cargo bench -p kinecon-benches --bench process`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use pipeline::{process, ProcessSettings};
use projection::MetricKind;

const SECONDS: f64 = 99.99; // 10,000 frames at 100 Hz

fn bench(c: &mut Criterion) {
    let model = synth::four_dof_model().expect("model");
    let motion = synth::Motion {
        duration_s: SECONDS,
        ..synth::Motion::default()
    };
    let r = synth::generate(&model, &motion).expect("generate");
    let noisy = synth::add_noise(&r.markers, 0.003, 20261212).expect("noise");
    let input = cli::accuracy::input_from_reference(&r, &noisy, motion.rate_hz);
    let frames = input.time.len();
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut g = c.benchmark_group(format!("process_trial_{frames}"));
    g.throughput(Throughput::Elements(frames as u64));
    g.sample_size(10);
    for (name, settings) in [
        ("default", ProcessSettings::default()),
        (
            "paper_6hz_identity",
            ProcessSettings::paper(6.0, MetricKind::Identity),
        ),
    ] {
        g.bench_function(format!("{name}_serial"), |b| {
            b.iter(|| serial.install(|| black_box(process(&model, &input, &settings).expect("ok"))))
        });
        g.bench_function(format!("{name}_parallel"), |b| {
            b.iter(|| black_box(process(&model, &input, &settings).expect("ok")))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
