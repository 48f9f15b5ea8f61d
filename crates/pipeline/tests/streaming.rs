//! A trial processed in blocks of frames (`process_streamed`, `ProcessSettings::block_frames`)
//! gives the results of the same trial processed whole: the smoothing in blocks with the
//! whole trial's λ and an overlap of 36 decay lengths beside each block (docs in
//! `pipeline::stream`) against the whole-trial smoothing, and every per-frame stage (driven
//! kinematics, projections, inverse dynamics) against the same stage on all frames at once.
//! The trial: synth's four-DOF reference over 40 s (4001 frames), 3 mm marker noise, every
//! marker missing over frames 1980–2029 (across the block boundary at 2000) and over the
//! first 30 frames.

use pipeline::{
    process, process_streamed, Block, BlockSink, Outcome, PipelineError, ProcessSettings,
    TrialInput,
};

const GAP: std::ops::Range<usize> = 1980..2030;
const LEAD: usize = 30;

fn trial() -> (natcoord::Model, TrialInput) {
    let model = synth::four_dof_model().expect("model");
    let motion = synth::Motion {
        duration_s: 40.0,
        ..synth::Motion::default()
    };
    let r = synth::generate(&model, &motion).expect("reference");
    let noisy = synth::add_noise(&r.markers, 0.003, 20261222).expect("noise");
    let m = model.markers().len();
    let mut markers = noisy.concat();
    for f in (0..LEAD).chain(GAP) {
        markers[f * m..(f + 1) * m].fill([f64::NAN; 3]);
    }
    let input = TrialInput {
        rate_hz: motion.rate_hz,
        time: r.time().to_vec(),
        markers,
        forces: vec![r.force_series().expect("the tip's body")],
    };
    (model, input)
}

fn settings(block_frames: usize) -> ProcessSettings {
    ProcessSettings {
        block_frames,
        ..ProcessSettings::default()
    }
}

/// Largest |a − b| over the frames both have finite, and whether they are finite at the same
/// entries.
fn largest(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            assert_eq!(x.is_finite(), y.is_finite(), "finite in one, not the other");
            if x.is_finite() {
                (x - y).abs()
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max)
}

fn largest_torque(a: &invdyn::TrialDynamics, b: &invdyn::TrialDynamics) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut worst: f64 = 0.0;
    for (fa, fb) in a.iter().zip(b.iter()) {
        assert_eq!(fa.status, fb.status);
        for (ja, jb) in fa.joints.iter().zip(fb.joints) {
            for c in 0..3 {
                if ja.torque[c].is_finite() {
                    worst = worst.max((ja.torque[c] - jb.torque[c]).abs());
                    worst = worst.max((ja.force[c] - jb.force[c]).abs());
                }
            }
        }
    }
    worst
}

#[test]
fn blocks_give_the_whole_trials_results() {
    let (model, input) = trial();
    let whole = process(&model, &input, &settings(10_000)).expect("whole");
    let blocked = process(&model, &input, &settings(1000)).expect("blocks");
    assert_eq!(blocked.time.len(), 4001);
    assert_eq!(whole.flagged_frames, blocked.flagged_frames);
    assert_eq!(whole.flagged_frames.len(), LEAD + GAP.len());
    let pairs = |o: &Outcome| {
        [
            (o.corrected.q.clone(), 1e-9),
            (o.corrected.qd.clone(), 1e-8),
            (o.corrected.qdd.clone(), 1e-6),
            (o.baseline.q.clone(), 1e-9),
            (o.baseline.qd.clone(), 1e-8),
            (o.baseline.qdd.clone(), 1e-6),
        ]
    };
    for (k, ((w, tol), (b, _))) in pairs(&whole).iter().zip(pairs(&blocked)).enumerate() {
        let d = largest(w, &b);
        assert!(
            d <= *tol,
            "array {k}: blocks differ by {d:e} (tolerance {tol:e})"
        );
    }
    let (dl, db) = (
        largest_torque(&whole.loads, &blocked.loads),
        largest_torque(&whole.baseline_loads, &blocked.baseline_loads),
    );
    assert!(
        dl < 1e-6 && db < 1e-6,
        "loads differ by {dl:e} and {db:e} N or N·m"
    );
    let statuses = |r: &[projection::FrameReport]| r.iter().map(|r| r.status).collect::<Vec<_>>();
    assert!(statuses(&whole.position_reports) == statuses(&blocked.position_reports));
    assert!(statuses(&whole.ik_reports) == statuses(&blocked.ik_reports));
    let rates = |o: &Outcome| {
        o.rate_reports
            .iter()
            .map(|r| r.acceleration.status)
            .collect::<Vec<_>>()
    };
    assert!(rates(&whole) == rates(&blocked));
    assert!(blocked.all_converged() == whole.all_converged());
    // the same smoothing report: the blocks' λ and noise levels are the whole trial's
    assert_eq!(whole.smoothing.len(), blocked.smoothing.len());
    for (w, b) in whole.smoothing.iter().zip(&blocked.smoothing) {
        assert_eq!(w.coordinate, b.coordinate);
        assert_eq!(w.value.to_bits(), b.value.to_bits(), "{}: λ", w.coordinate);
        assert_eq!(
            w.noise_sd.map(f64::to_bits),
            b.noise_sd.map(f64::to_bits),
            "{}",
            w.coordinate
        );
    }
    // a solved frame beside the gap and after it in both
    for k in [GAP.start - 1, GAP.end, 3999] {
        assert_eq!(
            blocked.loads.frame(k).map(|f| f.status),
            Some(invdyn::DynStatus::Solved),
            "frame {k}"
        );
    }
}

/// Counts the blocks and their frames; refuses the third when asked.
struct Counter {
    starts: Vec<(usize, usize)>,
    refuse_third: bool,
}

impl BlockSink for Counter {
    fn block(&mut self, b: Block<'_>) -> Result<(), String> {
        let n = b.corrected.q.len() / b.len();
        assert_eq!(b.baseline.q.len(), b.len() * n);
        assert_eq!(b.loads.len(), b.len());
        assert_eq!(b.ik_reports.len(), b.len());
        self.starts.push((b.start, b.len()));
        if self.refuse_third && self.starts.len() == 3 {
            return Err("the disk is full".into());
        }
        Ok(())
    }
}

#[test]
fn a_long_trial_reaches_the_sink_in_blocks_in_order_and_a_refusal_names_the_frames() {
    let (model, input) = trial();
    let mut c = Counter {
        starts: Vec::new(),
        refuse_third: false,
    };
    let observer = |_: pipeline::Stage, _: f64| {};
    let s = process_streamed(&model, &input, &settings(1000), &observer, &mut c).expect("ok");
    assert_eq!(s.blocks, 5);
    assert_eq!(
        c.starts,
        vec![
            (0, 1000),
            (1000, 1000),
            (2000, 1000),
            (3000, 1000),
            (4000, 1)
        ]
    );
    let names: Vec<&str> = s.timings.iter().map(|(n, _)| n.as_str()).collect();
    for stage in [
        "smoothing_measured",
        "ik_projection",
        "rate_projection",
        "inverse_dynamics",
    ] {
        assert!(names.contains(&stage), "{stage} timed: {names:?}");
    }
    // a trial no longer than a block goes whole, as one block
    let mut one = Counter {
        starts: Vec::new(),
        refuse_third: false,
    };
    let s = process_streamed(&model, &input, &settings(4001), &observer, &mut one).expect("ok");
    assert_eq!((s.blocks, one.starts), (1, vec![(0, 4001)]));

    let mut refusing = Counter {
        starts: Vec::new(),
        refuse_third: true,
    };
    let e = process_streamed(&model, &input, &settings(1000), &observer, &mut refusing)
        .expect_err("refused");
    assert!(
        matches!(
            e,
            PipelineError::Sink {
                first: 2000,
                last: 2999,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(e.to_string(), "frames 2000–2999: the disk is full");
    assert_eq!(refusing.starts.len(), 3, "nothing after the refusal");
}

#[test]
fn a_block_smaller_than_the_minimum_is_a_settings_error() {
    let (model, input) = trial();
    let e = process(&model, &input, &settings(10)).expect_err("refused");
    assert!(
        e.to_string().contains("block_frames must be at least 64"),
        "{e}"
    );
}
