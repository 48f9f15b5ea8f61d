//! Projection throughput on the four-DOF benchmark model (48 coordinates, 44 constraints):
//! one frame of position projection from the σ = 3 mm noisy markers of
//! `../shared/bench/four_dof/markers_noisy_3mm.trc`, velocity + acceleration projection of
//! one frame, and a 10,000-frame batch (the 201 frames tiled) serial vs parallel.
//! Figures in docs/PROJECTION.md ("Performance").
//!
//! Run: `cargo bench -p kinecon-benches --bench projection`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use natcoord::{BodyFit, MarkerMap, Model};
use projection::{
    project_position_frame, project_positions, project_positions_serial, project_rates,
    project_rates_frame, DenseSolver, Metric, MetricKind, ProjectionSettings, Solver, SparseSolver,
    Workspace,
};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn shared() -> PathBuf {
    std::env::var_os("KINECON_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("../shared"))
}

/// Measured coordinates (frames × 48) of the σ = 3 mm noisy markers (TRC in mm).
fn measured(model: &Model) -> Vec<f64> {
    let text = std::fs::read_to_string(shared().join("bench/four_dof/markers_noisy_3mm.trc"))
        .expect("markers_noisy_3mm.trc");
    let map = MarkerMap::new(model);
    let n = model.n_coords();
    let mut fits = vec![BodyFit::Missing; model.bodies.len()];
    let mut out = Vec::new();
    for line in text.lines().skip(5).filter(|l| !l.trim().is_empty()) {
        let v: Vec<f64> = line
            .split('\t')
            .skip(2)
            .map(|x| x.trim().parse::<f64>().expect("number") / 1000.0)
            .collect();
        let mk: Vec<[f64; 3]> = v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let mut q = vec![0.0; n];
        map.measured_coordinates(model, &mk, &mut q, &mut fits);
        out.extend(q);
    }
    out
}

/// Central-difference rates of a trajectory (100 Hz), one-sided at the ends.
fn rates(q: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let frames = q.len() / n;
    let h = 0.01;
    let mut qd = vec![0.0; q.len()];
    let mut qdd = vec![0.0; q.len()];
    for f in 0..frames {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(frames - 1));
        let c = f.clamp(1, frames - 2);
        for i in 0..n {
            qd[f * n + i] = (q[b * n + i] - q[a * n + i]) / (h * (b - a) as f64);
            qdd[f * n + i] =
                (q[(c + 1) * n + i] - 2.0 * q[c * n + i] + q[(c - 1) * n + i]) / (h * h);
        }
    }
    (qd, qdd)
}

fn bench(c: &mut Criterion) {
    let model = Model::from_file(root().join("examples/four_dof/model.json")).expect("model");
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
            "position_unit_sparse",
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
        g.bench_function("position_unit_dense_faer", |b| {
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
        g.bench_function("rates_unit_sparse", |b| {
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
            black_box(project_rates(&model, &metric, &bigp, &mut v, &mut a))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
