//! Inverse dynamics on the exact kinematics of the shared benchmark against the loads of an
//! independent dynamics engine (`truth_loads.csv`).

mod common;

use common::{flat, tip_loads};
use invdyn::{AppliedLoad, Formulation, InvDynSettings, InverseDynamics, NullSpaceMethod};

fn solve(settings: &InvDynSettings) -> (natcoord::Model, invdyn::TrialDynamics) {
    let model = testkit::model();
    let frames = testkit::truth_natural();
    let (q, qd, qdd) = flat(&frames);
    let loads = tip_loads(model.body_index("B4").expect("B4"));
    let r = InverseDynamics::new(&model, settings)
        .and_then(|id| id.solve(&q, &qd, &qdd, &loads))
        .expect("solve");
    (model, r)
}

#[test]
fn physical_formulation_matches_truth_loads_in_every_frame() {
    let (model, r) = solve(&InvDynSettings::default());
    let (h, rows) = testkit::read_bench_csv("truth_loads.csv");
    let ours = invdyn::loads_header(&model);
    assert_eq!(
        &ours[..h.len()],
        &h[..],
        "joint_loads layout starts like truth_loads.csv"
    );
    let mut worst = 0.0f64;
    for (fd, row) in r.iter().zip(&rows) {
        assert_eq!(fd.status, invdyn::DynStatus::Solved);
        let mine = invdyn::loads_row(&model, fd);
        for (a, b) in mine.iter().zip(&row[1..]) {
            worst = worst.max((a - b).abs());
        }
        assert!(fd.residuals.equations_of_motion < 1e-9);
    }
    assert!(
        worst <= 1e-6,
        "max deviation from truth_loads.csv: {worst:e}"
    );
}

#[test]
fn null_space_bases_from_svd_and_qr_give_the_same_split_and_the_physical_torques() {
    let (_, phys) = solve(&InvDynSettings::default());
    let mut worst_tau = 0.0f64;
    let mut per_method = Vec::new();
    for method in [NullSpaceMethod::Svd, NullSpaceMethod::Qr] {
        let s = InvDynSettings {
            formulation: Formulation::NullSpace,
            null_space: method,
            ..Default::default()
        };
        let (_, ns) = solve(&s);
        for (a, b) in ns.iter().zip(&phys) {
            assert_eq!(a.status, invdyn::DynStatus::Solved);
            assert!(a.residuals.equations_of_motion < 1e-9);
            for (ja, jb) in a.joints.iter().zip(b.joints) {
                worst_tau = worst_tau.max((ja.torque[0] - jb.torque[0]).abs());
            }
        }
        per_method.push(ns);
    }
    assert!(
        worst_tau < 1e-8,
        "null-space torques differ from physical by {worst_tau:e}"
    );
    // Same λ (hence the same F_c = C_qᵀλ and F_f = rhs − F_c) from both bases.
    let mut worst_l = 0.0f64;
    for (a, b) in per_method[0].iter().zip(&per_method[1]) {
        for (x, y) in a.lambda.iter().zip(b.lambda) {
            worst_l = worst_l.max((x - y).abs());
        }
    }
    assert!(
        worst_l < 1e-8,
        "SVD and QR multipliers differ by {worst_l:e}"
    );
}

#[test]
fn null_space_multipliers_are_not_the_physical_reactions() {
    // The minimal-norm split moves part of the driving couples into the row space of C_q:
    // its point multipliers differ from the true reactions by several newtons.
    let (model, phys) = solve(&InvDynSettings::default());
    let s = InvDynSettings {
        formulation: Formulation::NullSpace,
        ..Default::default()
    };
    let (_, ns) = solve(&s);
    let mut worst = 0.0f64;
    for (a, b) in ns.iter().zip(&phys) {
        for (ja, jb) in a.joints.iter().zip(b.joints) {
            for d in 0..3 {
                worst = worst.max((ja.force[d] - jb.force[d]).abs());
            }
        }
    }
    eprintln!(
        "{}: max |λ_point(null space) − F_reaction| = {worst:.3} N",
        model.name()
    );
    assert!(worst > 1.0 && worst < 50.0, "{worst}");
}

#[test]
fn a_free_joint_reports_the_residual_force_and_moment_of_a_floating_base() {
    // Replace the revolute J1 (ground → B1) by a free joint at the same point: on the exact
    // kinematics, its residual force must be J1's reaction force, its residual moment J1's
    // reaction moment plus the driving torque about the axis; J2–J4 are unchanged.
    let mut v: serde_json::Value = serde_json::from_str(&testkit::model_json()).expect("json");
    let j1 = &mut v["joints"][0];
    j1["type"] = "free".into();
    j1.as_object_mut().expect("object").remove("axis");
    let free = natcoord::Model::from_json_str(&v.to_string(), "free").expect("free model");
    assert_eq!(
        (free.n_constraints(), free.n_drivers()),
        (39, 9),
        "5 fewer constraints, 5 more drivers"
    );
    let frames = testkit::truth_natural();
    let (q, qd, qdd) = flat(&frames);
    let loads = tip_loads(free.body_index("B4").expect("B4"));
    let s = InvDynSettings::default();
    let a = InverseDynamics::new(&free, &s)
        .and_then(|id| id.solve(&q, &qd, &qdd, &loads))
        .expect("free");
    let (model, b) = solve(&s);
    let mut worst = 0.0f64;
    for (k, (fa, fb)) in a.iter().zip(&b).enumerate() {
        assert_eq!(fa.status, invdyn::DynStatus::Solved);
        let w = model.joint_axis(0, &frames[k].1).expect("axis");
        let (ja, jb) = (&fa.joints[0], &fb.joints[0]);
        for (d, &w_d) in w.iter().enumerate() {
            worst = worst.max((ja.force[d] - jb.force[d]).abs());
            let m = jb.moment[d] + jb.torque[0] * w_d;
            worst = worst.max((ja.torque[d] - m).abs());
        }
        for (x, y) in fa.joints[1..].iter().zip(&fb.joints[1..]) {
            for d in 0..3 {
                worst = worst.max((x.force[d] - y.force[d]).abs());
            }
            worst = worst.max((x.torque[0] - y.torque[0]).abs());
        }
    }
    assert!(worst < 1e-8, "free vs revolute base differ by {worst:e}");
}

/// Every frame solved one at a time by the one-frame tier.
fn frame_by_frame(
    id: &InverseDynamics<'_>,
    (q, qd, qdd): (&[f64], &[f64], &[f64]),
    loads: &[Vec<AppliedLoad>],
) -> Vec<invdyn::FrameDynamics> {
    let n = id.model().n_coords();
    let mut ws = id.workspace();
    (0..q.len() / n)
        .map(|k| {
            let r = k * n..(k + 1) * n;
            let mut fd = invdyn::FrameDynamics::default();
            let l = loads.get(k).map(|v| v.as_slice()).unwrap_or(&[]);
            id.frame(&mut ws, &q[r.clone()], &qd[r.clone()], &qdd[r], l, &mut fd)
                .expect("shapes");
            fd
        })
        .collect()
}

/// The same status, and for a solved frame the same multipliers, joint loads and residuals
/// bit for bit.
fn assert_same_frames(a: &invdyn::TrialDynamics, b: &[invdyn::FrameDynamics]) {
    assert_eq!(a.len(), b.len());
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (k, (x, y)) in a.iter().zip(b.iter().map(|f| f.view())).enumerate() {
        assert_eq!(x.status, y.status, "frame {k}: status");
        if x.status != invdyn::DynStatus::Solved {
            continue;
        }
        assert_eq!(bits(x.lambda), bits(y.lambda), "frame {k}: λ");
        for (j, (u, v)) in x.joints.iter().zip(y.joints).enumerate() {
            for (p, q) in [
                (&u.force, &v.force),
                (&u.moment, &v.moment),
                (&u.torque, &v.torque),
            ] {
                assert_eq!(bits(p), bits(q), "frame {k}, joint {j}");
            }
        }
        let r = |f: invdyn::FrameView| {
            let r = &f.residuals;
            bits(&[
                r.equations_of_motion,
                r.position,
                r.velocity,
                r.acceleration,
            ])
        };
        assert_eq!(r(x), r(y), "frame {k}: residuals");
    }
}

#[test]
fn a_trial_solved_in_lanes_equals_the_one_frame_solver_bit_for_bit() {
    // the exact benchmark kinematics with its tip force, and the same frames with noise on
    // q, q̇, q̈ (inconsistent kinematics, as the filtered-only baseline has); 201 frames, so
    // the last batch of lanes (8 frames each) is partial
    let model = testkit::model();
    let frames = testkit::truth_natural();
    let (q, qd, qdd) = flat(&frames);
    let loads = tip_loads(model.body_index("B4").expect("B4"));
    let s = InvDynSettings::default();
    let mut noisy = (q.clone(), qd.clone(), qdd.clone());
    let mut e = testkit::uniform(0x2545_F491_4F6C_DD1Du64);
    for v in noisy.0.iter_mut() {
        *v += 4e-3 * e();
    }
    for v in noisy.1.iter_mut().chain(noisy.2.iter_mut()) {
        *v += 0.1 * e();
    }
    let id = InverseDynamics::new(&model, &s).expect("analysis");
    for (a, b, c) in [(&q, &qd, &qdd), (&noisy.0, &noisy.1, &noisy.2)] {
        let lanes = id.solve(a, b, c, &loads).expect("lanes");
        let one = frame_by_frame(&id, (a, b, c), &loads);
        assert!(one.iter().all(|f| f.status == invdyn::DynStatus::Solved));
        assert_same_frames(&lanes, &one);
    }
}

#[test]
fn bad_frames_in_a_batch_get_the_one_frame_status_and_leave_their_neighbours_unchanged() {
    let model = testkit::model();
    let n = model.n_coords();
    let frames = testkit::truth_natural();
    let (mut q, mut qd, qdd) = flat(&frames[..40]);
    let mut loads = tip_loads(model.body_index("B4").expect("B4"));
    let s = InvDynSettings::default();
    // frame 3: a NaN velocity; frame 10: body 2's u parallel to its v (no couple solves);
    // frame 17: a non-finite load; frames 24–31: a whole batch of NaN
    qd[3 * n + 5] = f64::NAN;
    let b2 = model.body_index("B2").expect("B2") * natcoord::NB;
    for d in 0..3 {
        q[10 * n + b2 + 6 + d] = q[10 * n + b2 + 9 + d];
    }
    loads[17][0].force[1] = f64::INFINITY;
    for v in &mut q[24 * n..32 * n] {
        *v = f64::NAN;
    }
    let id = InverseDynamics::new(&model, &s).expect("analysis");
    let lanes = id.solve(&q, &qd, &qdd, &loads[..40]).expect("lanes");
    let one = frame_by_frame(&id, (&q, &qd, &qdd), &loads);
    assert_same_frames(&lanes, &one);
    for k in [3, 10, 17, 24, 31] {
        assert_ne!(one[k].status, invdyn::DynStatus::Solved, "frame {k} is bad");
    }
    assert_eq!(one[4].status, invdyn::DynStatus::Solved);
}

/// A trial solved in two parts (cut at a frame that is not a multiple of the lanes' 8) and
/// joined by `TrialDynamics::append` is the trial solved whole, frame for frame.
#[test]
fn parts_appended_equal_the_whole_trial() {
    let model = testkit::model();
    let (q, qd, qdd) = flat(&testkit::truth_natural());
    let loads = tip_loads(model.body_index("B4").expect("B4"));
    let id = InverseDynamics::new(&model, &InvDynSettings::default()).expect("id");
    let whole = id.solve(&q, &qd, &qdd, &loads).expect("whole");
    let n = model.n_coords();
    let cut = 77;
    let mut joined = id
        .solve(
            &q[..cut * n],
            &qd[..cut * n],
            &qdd[..cut * n],
            &loads[..cut],
        )
        .expect("first part");
    let tail = loads.get(cut..).unwrap_or(&[]);
    joined.append(
        id.solve(&q[cut * n..], &qd[cut * n..], &qdd[cut * n..], tail)
            .expect("second part"),
    );
    assert_eq!(joined.len(), whole.len());
    for (k, (a, b)) in joined.iter().zip(whole.iter()).enumerate() {
        assert_eq!(a.status, b.status, "frame {k}");
        assert_eq!(a.lambda, b.lambda, "frame {k}");
        assert_eq!(
            invdyn::loads_row(&model, a),
            invdyn::loads_row(&model, b),
            "frame {k}"
        );
    }
}
