//! Projection throughput on the four-DOF benchmark model (48 coordinates, 44 constraints):
//! one frame of position projection from the σ = 3 mm noisy markers of
//! `../shared/bench/four_dof/markers_noisy_3mm.trc`, velocity + acceleration projection of
//! one frame, both together, a 10,000-frame batch (the 201 frames tiled) serial vs
//! parallel, and position + rates per frame for generated chains of 4–32 bodies.
//! Figures in docs/PERFORMANCE.md.
//!
//! Run: `cargo bench -p kinecon-benches --bench projection`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use kinecon_benches::{chain_model, four_dof, measured, noisy_frames, rates};
use kinecon_benches::{LaneBuild, Lanes};
use natcoord::Model;
use projection::{
    project_position_frame, project_positions, project_positions_serial, project_rates,
    project_rates_frame, DenseSolver, Metric, MetricKind, ProjectionSettings, Solver, SparseSolver,
    Workspace, LANES,
};

/// Position then velocity + acceleration projection of one frame, the rates from
/// precomputed central differences of the projected trajectory.
#[allow(clippy::too_many_arguments)]
fn full_frame(
    model: &Model,
    metric: &Metric,
    s: &ProjectionSettings,
    q: &mut [f64],
    qd: &mut [f64],
    qdd: &mut [f64],
    ws: &mut Workspace,
) {
    black_box(project_position_frame(model, metric, s, q, ws));
    black_box(project_rates_frame(model, metric, q, qd, qdd, ws));
}

/// Position + rates per frame for a generated N-body chain (σ = 3 mm on the points).
fn model_size(c: &mut Criterion) {
    let mut g = c.benchmark_group("projection_model_size");
    g.throughput(Throughput::Elements(1));
    for bodies in [4usize, 8, 16, 32] {
        let model = chain_model(bodies);
        let n = model.n_coords();
        let settings = ProjectionSettings::default();
        let metric = Metric::new(&model, &settings.metric).expect("metric");
        let frames = 64;
        let q0 = noisy_frames(&model, frames, 0.003, 11);
        let mut p = q0.clone();
        project_positions(&model, &metric, &settings, &mut p);
        let qd0: Vec<f64> = noisy_frames(&model, frames, 0.01, 12)
            .iter()
            .zip(&p)
            .map(|(a, b)| 10.0 * (a - b))
            .collect();
        let qdd0: Vec<f64> = qd0.iter().map(|x| 30.0 * x).collect();
        let mut ws = Workspace::new(&model);
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut f = 0;
        g.bench_with_input(
            BenchmarkId::new("position_rates", bodies),
            &bodies,
            |b, _| {
                b.iter(|| {
                    let s = f * n..(f + 1) * n;
                    q.copy_from_slice(&q0[s.clone()]);
                    qd.copy_from_slice(&qd0[s.clone()]);
                    qdd.copy_from_slice(&qdd0[s]);
                    f = (f + 1) % frames;
                    full_frame(
                        &model, &metric, &settings, &mut q, &mut qd, &mut qdd, &mut ws,
                    )
                })
            },
        );
    }
    g.finish();
}

fn bench(c: &mut Criterion) {
    let model = four_dof();
    let n = model.n_coords();
    let q0 = measured(&model);
    let frames = q0.len() / n;
    let mut projected = q0.clone();
    let settings = ProjectionSettings::default();
    let metric = Metric::new(&model, &settings.metric).expect("metric");
    project_positions(&model, &metric, &settings, &mut projected);
    let (qd0, qdd0) = rates(&projected, n);

    let mut g = c.benchmark_group("projection_frame");
    g.throughput(Throughput::Elements(1));
    for (name, kind, chord) in [
        (
            "position_markers_sparse",
            settings.metric.clone(),
            settings.chord_steps,
        ),
        (
            "position_identity_plain_newton_sparse",
            MetricKind::Identity,
            0,
        ),
    ] {
        let s = ProjectionSettings {
            metric: kind.clone(),
            chord_steps: chord,
            ..settings.clone()
        };
        let m = Metric::new(&model, &kind).expect("metric");
        let mut ws = Workspace::new(&model);
        let mut q = vec![0.0; n];
        let mut f = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                q.copy_from_slice(&q0[f * n..(f + 1) * n]);
                f = (f + 1) % frames;
                black_box(project_position_frame(&model, &m, &s, &mut q, &mut ws))
            })
        });
    }
    {
        let mut ws = DenseSolver.workspace(&model);
        let mut q = vec![0.0; n];
        let mut f = 0;
        g.bench_function("position_markers_dense_faer", |b| {
            b.iter(|| {
                q.copy_from_slice(&q0[f * n..(f + 1) * n]);
                f = (f + 1) % frames;
                black_box(projection::project_position_frame_with(
                    &model,
                    &DenseSolver,
                    &metric,
                    &settings,
                    &mut q,
                    &mut ws,
                ))
            })
        });
    }
    {
        let mut ws = Workspace::new(&model);
        let (mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n]);
        let mut f = 0;
        g.bench_function("rates_markers_sparse", |b| {
            b.iter(|| {
                qd.copy_from_slice(&qd0[f * n..(f + 1) * n]);
                qdd.copy_from_slice(&qdd0[f * n..(f + 1) * n]);
                let r = project_rates_frame(
                    &model,
                    &metric,
                    &projected[f * n..(f + 1) * n],
                    &mut qd,
                    &mut qdd,
                    &mut ws,
                );
                f = (f + 1) % frames;
                black_box(r)
            })
        });
    }
    {
        let mut ws = Workspace::new(&model);
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut f = 0;
        g.bench_function("position_and_rates_markers_sparse", |b| {
            b.iter(|| {
                let s = f * n..(f + 1) * n;
                q.copy_from_slice(&q0[s.clone()]);
                qd.copy_from_slice(&qd0[s.clone()]);
                qdd.copy_from_slice(&qdd0[s]);
                f = (f + 1) % frames;
                full_frame(
                    &model, &metric, &settings, &mut q, &mut qd, &mut qdd, &mut ws,
                )
            })
        });
    }
    g.finish();

    // LANES frames at a time (the path of project_positions / project_rates): position +
    // rates of one batch, throughput in frames; the run-time dispatched build (AVX2 + FMA
    // where the CPU has them) and the baseline build.
    let mut g = c.benchmark_group("projection_lanes");
    g.throughput(Throughput::Elements(LANES as u64));
    for (build, name) in [
        (LaneBuild::Dispatched, "position_and_rates_markers"),
        (
            LaneBuild::Baseline,
            "position_and_rates_markers_baseline_build",
        ),
    ] {
        let mut lanes = Lanes::new(&model, build);
        let b = n * LANES;
        let (mut q, mut qd, mut qdd) = (vec![0.0; b], vec![0.0; b], vec![0.0; b]);
        let batches = frames / LANES;
        let mut k = 0;
        g.bench_function(name, |bch| {
            bch.iter(|| {
                let s = k * b..(k + 1) * b;
                q.copy_from_slice(&q0[s.clone()]);
                qd.copy_from_slice(&qd0[s.clone()]);
                qdd.copy_from_slice(&qdd0[s]);
                k = (k + 1) % batches;
                lanes.positions(&metric, &settings, &mut q);
                lanes.rates(&metric, &q, &mut qd, &mut qdd);
            })
        });
    }
    g.finish();

    // 10,000 frames: the 201 measured frames tiled.
    const BATCH: usize = 10_000;
    let big: Vec<f64> = (0..BATCH)
        .flat_map(|k| q0[(k % frames) * n..(k % frames + 1) * n].iter().copied())
        .collect();
    let bigp: Vec<f64> = (0..BATCH)
        .flat_map(|k| {
            projected[(k % frames) * n..(k % frames + 1) * n]
                .iter()
                .copied()
        })
        .collect();
    let bigv: Vec<f64> = (0..BATCH)
        .flat_map(|k| qd0[(k % frames) * n..(k % frames + 1) * n].iter().copied())
        .collect();
    let biga: Vec<f64> = (0..BATCH)
        .flat_map(|k| qdd0[(k % frames) * n..(k % frames + 1) * n].iter().copied())
        .collect();
    let mut g = c.benchmark_group("projection_batch_10k");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.sample_size(20);
    let mut q = big.clone();
    g.bench_function("positions_serial", |b| {
        b.iter(|| {
            q.copy_from_slice(&big);
            black_box(
                project_positions_serial(&model, &SparseSolver, &metric, &settings, &mut q)
                    .expect("dims"),
            )
        })
    });
    g.bench_function("positions_parallel", |b| {
        b.iter(|| {
            q.copy_from_slice(&big);
            black_box(project_positions(&model, &metric, &settings, &mut q))
        })
    });
    let (mut v, mut a) = (bigv.clone(), biga.clone());
    // every frame projected (the noisy rates are never consistent to rounding anyway)
    let always = projection::RateTolerances {
        consistent: 0.0,
        ..Default::default()
    };
    g.bench_function("rates_serial", |b| {
        let mut ws = Workspace::new(&model);
        b.iter(|| {
            v.copy_from_slice(&bigv);
            a.copy_from_slice(&biga);
            for ((qf, vf), af) in bigp.chunks(n).zip(v.chunks_mut(n)).zip(a.chunks_mut(n)) {
                black_box(project_rates_frame(&model, &metric, qf, vf, af, &mut ws));
            }
        })
    });
    g.bench_function("rates_parallel", |b| {
        b.iter(|| {
            v.copy_from_slice(&bigv);
            a.copy_from_slice(&biga);
            black_box(project_rates(
                &model, &metric, always, &bigp, &mut v, &mut a,
            ))
        })
    });
    g.finish();
}

criterion_group!(benches, bench, model_size);
criterion_main!(benches);
