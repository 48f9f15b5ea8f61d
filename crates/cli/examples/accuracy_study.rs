//! Accuracy study on synthetic trials of the four-DOF mechanism: every pipeline variant on
//! the same noisy trials (several motions, rates, noise levels and seeds), mean over the
//! four joints of the RMS torque and reaction-force errors, interior and all frames.
//!
//!     cargo run --release -p cli --example accuracy_study [-- --quick]

use cli::accuracy::{compare, input_from_reference, Truth};
use cli::pipeline::{process_trial, ProcessSettings, Sequence, Smoother};
use filter::SplineSettings;
use projection::MetricKind;

fn motions() -> Vec<(String, synth::Motion)> {
    let base = synth::Motion::default();
    let mut v = vec![("spec".to_string(), base.clone())];
    let mut a = base.clone();
    a.delta_deg = vec![-60.0, 30.0, 45.0, -40.0];
    a.amp_deg = vec![15.0, 10.0, 25.0, 15.0];
    a.freq_hz = vec![1.3, 0.7, 1.2, 2.4];
    a.duration_s = 3.0;
    v.push(("alt1".into(), a));
    let mut b = base;
    b.delta_deg = vec![30.0, -20.0, 70.0, 50.0];
    b.amp_deg = vec![20.0, 20.0, 10.0, 30.0];
    b.freq_hz = vec![0.5, 1.6, 2.0, 1.0];
    b.duration_s = 2.5;
    v.push(("alt2".into(), b));
    v
}

fn variants() -> Vec<(String, ProcessSettings)> {
    let spline = |order: usize, f: f64| {
        Smoother::Spline(SplineSettings {
            order,
            smoothing_factor: f,
            ..SplineSettings::default()
        })
    };
    let mut v = vec![
        (
            "paper identity 6Hz".into(),
            ProcessSettings::paper(6.0, MetricKind::Identity),
        ),
        (
            "paper unit 6Hz".into(),
            ProcessSettings::paper(6.0, MetricKind::Unit { ell: 0.1 }),
        ),
        (
            "paper markers 6Hz".into(),
            ProcessSettings::paper(
                6.0,
                MetricKind::Markers {
                    regularization: 1e-4,
                },
            ),
        ),
    ];
    for order in [5] {
        for f in [0.3, 1.0, 3.0] {
            let s = ProcessSettings {
                smoother: spline(order, f),
                ..ProcessSettings::default()
            };
            v.push((format!("ik+spline m{order} x{f}"), s));
        }
    }
    for order in [3, 4, 5] {
        for f in [0.3, 1.0, 3.0] {
            let s = ProcessSettings {
                sequence: Sequence::JointAngles,
                parameters: cli::pipeline::ParameterSource::Model,
                smoother: spline(order, f),
                ..ProcessSettings::default()
            };
            v.push((format!("angles m{order} x{f}"), s));
        }
    }
    let s = ProcessSettings {
        sequence: Sequence::FilterThenProject,
        smoother: spline(3, 30.0),
        ..ProcessSettings::default()
    };
    v.push(("spline x30 then project".into(), s));
    v
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let model = synth::four_dof_model().expect("model");
    let noise = if quick {
        vec![3.0]
    } else {
        vec![1.0, 3.0, 10.0]
    };
    let rates = if quick {
        vec![100.0]
    } else {
        vec![100.0, 200.0]
    };
    let seeds: Vec<u64> = if quick { vec![1] } else { vec![1, 2] };
    let vars = variants();
    // sums[variant] = (torque_int, force_int, torque_all, force_all, filt_torque_int, filt_force_int, n)
    let mut rows: Vec<Vec<[f64; 4]>> = vec![Vec::new(); vars.len()];
    let mut base_rows: Vec<Vec<[f64; 4]>> = vec![Vec::new(); vars.len()];
    for (mname, m0) in motions() {
        for &rate in &rates {
            let mut m = m0.clone();
            m.rate_hz = rate;
            let r = synth::generate(&model, &m).expect("generate");
            let truth = Truth::from_reference(&model, &r).expect("truth");
            for &sigma in &noise {
                for &seed in &seeds {
                    let noisy = synth::add_noise(&r.markers, sigma / 1000.0, seed).expect("noise");
                    let input = input_from_reference(&r, &noisy, rate);
                    let mut line = format!("{mname:5} {rate:4} Hz {sigma:4} mm s{seed}:");
                    for (vi, (_, s)) in vars.iter().enumerate() {
                        let o = process_trial(&model, &input, s).expect("process");
                        let c = compare(&model, &o, &truth, 0.1);
                        rows[vi].push([
                            c.corrected_interior.torque_mean,
                            c.corrected_interior.force_mean,
                            c.corrected_all.torque_mean,
                            c.corrected_all.force_mean,
                        ]);
                        base_rows[vi].push([
                            c.filtered_interior.torque_mean,
                            c.filtered_interior.force_mean,
                            c.filtered_all.torque_mean,
                            c.filtered_all.force_mean,
                        ]);
                        line += &format!(" {:.3}", c.corrected_interior.torque_mean);
                    }
                    eprintln!("{line}");
                }
            }
        }
    }
    println!("| variant | torque int | force int | torque all | force all | filtered-only torque int | force int | torque all | force all |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (vi, (name, _)) in vars.iter().enumerate() {
        let mean =
            |r: &Vec<[f64; 4]>, i: usize| r.iter().map(|x| x[i]).sum::<f64>() / r.len() as f64;
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            mean(&rows[vi], 0),
            mean(&rows[vi], 1),
            mean(&rows[vi], 2),
            mean(&rows[vi], 3),
            mean(&base_rows[vi], 0),
            mean(&base_rows[vi], 1),
            mean(&base_rows[vi], 2),
            mean(&base_rows[vi], 3)
        );
    }
}
