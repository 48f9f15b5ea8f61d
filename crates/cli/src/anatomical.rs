//! The anatomical outputs of `kinecon process` (issue 22 §3), from `gait::analyse`:
//!
//! * `joint_angles.csv` — `time`, then per analysed joint `<joint>_flexion`, `_adduction`,
//!   `_rotation` (a revolute joint `_flexion` only; the pelvis `pelvis_tilt`,
//!   `_obliquity`, `_rotation`), degrees;
//! * `joint_moments.csv` — the same names for the joints between two segments, net internal
//!   moments in N·m/kg; `joint_moments_Nm.csv` the same in N·m;
//! * `joint_powers.csv` — `<joint>_power` in W/kg, then `<joint>_power_W` in W.
//! * `gait_cycles.csv` — every column above at 0–100 % of the gait cycles of each side
//!   (mean ± SD; the pelvis's obliquity and rotation negated for the left cycles, so that
//!   "up" and "forward" are the cycle's side), and the gait panels in `plots/`.
//!
//! Signs and axes: the `gait` crate (`gait::anatomy`): flexion/dorsiflexion angles positive;
//! extensor (hip, knee), plantarflexor (ankle), abductor and external-rotator moments
//! positive; left mirrored onto right. Written only when the model's bodies carry
//! anatomical frames (templates with segment `frame`s).

use anyhow::Context;
use gait::{GaitSettings, GaitTables, MomentFrame, Table};
use natcoord::Model;
use pipeline::Outcome;
use std::path::{Path, PathBuf};

/// The file names, in the order [`write()`] writes them.
pub const FILES: [&str; 4] = [
    "joint_angles.csv",
    "joint_moments.csv",
    "joint_moments_Nm.csv",
    "joint_powers.csv",
];

/// The anatomical tables of `outcome`, or `None` (with the reason) when the model has no
/// anatomical frames. `moments_in` and `mass` given for a model without frames is an
/// error: they would have no effect.
pub fn tables(
    model: &Model,
    outcome: &Outcome,
    moments_in: Option<MomentFrame>,
    mass_kg: Option<f64>,
) -> anyhow::Result<Result<GaitTables, String>> {
    let settings = GaitSettings {
        moments_in: moments_in.unwrap_or_default(),
        mass_kg,
    };
    settings
        .validate()
        .map_err(|e| anyhow::anyhow!("--mass: {e}"))?;
    if gait::anatomy::anatomical_joints(model).is_empty() {
        if moments_in.is_some() || mass_kg.is_some() {
            anyhow::bail!(
                "--moments-in and --mass need a model whose bodies carry anatomical frames \
                 (none in {}; calibrate it from a template whose segments give a `frame`)",
                model.name()
            );
        }
        return Ok(Err(format!(
            "no joint angles or moments in the joint coordinate system: the model {} gives \
             its bodies no anatomical frames",
            model.name()
        )));
    }
    let c = &outcome.corrected;
    Ok(Ok(gait::analyse(
        model,
        &c.q,
        &c.qd,
        &outcome.loads,
        &settings,
    )?))
}

/// Writes the four tables into `dir` (each whole, never over an input).
pub fn write(
    dir: &Path,
    time: &[f64],
    t: &GaitTables,
    inputs: &[&Path],
) -> anyhow::Result<Vec<PathBuf>> {
    let powers = Table {
        columns: t
            .powers_per_kg
            .columns
            .iter()
            .cloned()
            .chain(t.powers_w.columns.iter().map(|c| format!("{c}_W")))
            .collect(),
        values: Vec::new(),
    };
    let mut files = Vec::new();
    for (name, table, extra) in [
        (FILES[0], &t.angles, None),
        (FILES[1], &t.moments_per_kg, None),
        (FILES[2], &t.moments_nm, None),
        (FILES[3], &t.powers_per_kg, Some(&t.powers_w)),
    ] {
        let path = dir.join(name);
        let columns = if extra.is_some() {
            &powers.columns
        } else {
            &table.columns
        };
        let header: Vec<String> = std::iter::once("time".to_string())
            .chain(columns.iter().cloned())
            .collect();
        crate::io::write_csv_rows(&path, &header, time.len(), inputs, |k, row| {
            row.push(time[k]);
            row.extend(table.row(k));
            if let Some(w) = extra {
                row.extend(w.row(k));
            }
        })?;
        files.push(path);
    }
    Ok(files)
}

/// report.json's `anatomical` section.
pub fn report_json(t: &Result<GaitTables, String>, moments_in: MomentFrame) -> serde_json::Value {
    match t {
        Err(why) => serde_json::json!({"written": false, "reason": why}),
        Ok(t) => serde_json::json!({
            "written": true,
            "files": FILES,
            "mass_kg": t.mass_kg,
            "moments_in": moments_in,
            "joints": t.joints.iter().map(|j| serde_json::json!({
                "name": j.name,
                "kind": format!("{:?}", j.anatomy).to_lowercase(),
                "side": format!("{:?}", j.side).to_lowercase(),
                "angles": j.angle_names(),
            })).collect::<Vec<_>>(),
            "conventions": "angles: Grood & Suntay joint coordinate system (e1 = proximal z, e3 = distal y, e2 floating), Cardan z-x-y of the proximal-to-distal rotation, degrees, flexion/dorsiflexion, adduction, internal rotation positive, left mirrored; moments: net internal (proximal on distal), orthogonal projection on each JCS axis, extensor/plantarflexor, abductor and external-rotator positive; powers M·(ω_distal − ω_proximal), positive = generation",
        }),
    }
}

/// The gait events (from the force series on the feet), the cycles per side and every
/// anatomical column normalised over them.
#[derive(Clone, Debug)]
pub struct Cycles {
    /// Foot strikes and foot offs.
    pub events: Vec<gait::GaitEvent>,
    /// Cycles per side (and the rejected ones).
    pub cycles: gait::GaitCycles,
    /// The curves (101 points per cycle), mean ± SD per channel and side.
    pub curves: gait::CycleCurves,
}

/// The side of a body by OpenSim's suffix.
/// Events from the vertical force (along −gravity) of every force series applied to a
/// body named `…_r` or `…_l` (threshold 20 N, `gait::ForceEventSettings`) — or, when they
/// make no whole cycle, from the foot markers (Zeni et al. 2008; each event records its
/// source) — the cycles, and
/// the angles, moments (N·m/kg) and powers (W/kg) normalised over them; `Err` with the
/// reason when there are no cycles.
pub fn cycles(
    model: &Model,
    forces: &[invdyn::ExternalForceSeries],
    q: &[f64],
    time: &[f64],
    t: &GaitTables,
) -> anyhow::Result<Result<Cycles, String>> {
    let g = nalgebra::Vector3::from(model.gravity());
    let Some(up) = (-g).try_normalize(1e-12) else {
        return Ok(Err(
            "no gravity: no vertical force for the gait events".into()
        ));
    };
    let feet: Vec<(gait::Side, &invdyn::ExternalForceSeries, Vec<f64>)> = forces
        .iter()
        .filter_map(|f| {
            let side = gait::Side::of_name(&model.bodies().get(f.body)?.name)?;
            let fz = f
                .force
                .iter()
                .map(|v| up.dot(&nalgebra::Vector3::from(*v)))
                .collect();
            Some((side, f, fz))
        })
        .collect();
    let series: Vec<gait::ForceSeries<'_>> = feet
        .iter()
        .map(|(side, f, fz)| gait::ForceSeries {
            side: *side,
            name: &f.name,
            time: &f.time,
            vertical_force: fz,
        })
        .collect();
    let settings = gait::CycleSettings::default();
    let from_forces = if series.is_empty() {
        Vec::new()
    } else {
        gait::force_events(&series, &gait::ForceEventSettings::default())?
    };
    let mut events = from_forces.clone();
    let mut cycles = gait::gait_cycles(&events, &settings)?;
    // no whole cycle from the plates (none, or one contact per foot, as overground trials
    // over one or two plates): the events from the markers, which see every step
    if cycles.cycles.is_empty() {
        match marker_events(model, q, time, t, up)? {
            Ok(e) => {
                let c = gait::gait_cycles(&e, &settings)?;
                if !c.cycles.is_empty() {
                    (events, cycles) = (e, c);
                }
            }
            Err(why) if from_forces.is_empty() => return Ok(Err(why)),
            Err(_) => {}
        }
    }
    if cycles.cycles.is_empty() {
        return Ok(Err(format!(
            "{} gait events from the forces, and none from the markers, make a complete cycle \
             (strike, foot off, strike of one foot)",
            from_forces.len()
        )));
    }
    let tables = [&t.angles, &t.moments_per_kg, &t.powers_per_kg];
    let suffixes = ["_deg", "_Nm_per_kg", "_W_per_kg"];
    let names: Vec<Vec<String>> = tables
        .iter()
        .zip(suffixes)
        .map(|(tab, s)| tab.columns.iter().map(|c| format!("{c}{s}")).collect())
        .collect();
    let values: Vec<Vec<Vec<f64>>> = tables
        .iter()
        .map(|tab| tab.columns.iter().filter_map(|c| tab.column(c)).collect())
        .collect();
    // the ground joint's obliquity and rotation read for the side whose cycle it is (as a
    // gait lab plots the pelvis: the left cycles' curves mirrored, "up" and "forward" the
    // left side's); tilt needs no mirror
    let mirrored: Vec<Option<Vec<f64>>> = t
        .angles
        .columns
        .iter()
        .zip(&values[0])
        .map(|(col, v)| {
            let ground = t.joints.iter().any(|j| {
                j.anatomy == gait::Anatomy::Ground
                    && (*col == format!("{}_obliquity", j.name)
                        || *col == format!("{}_rotation", j.name))
            });
            ground.then(|| v.iter().map(|x| -x).collect())
        })
        .collect();
    let mut channels = Vec::new();
    for (k, tab) in tables.iter().enumerate() {
        for (c, col) in tab.columns.iter().enumerate() {
            let joint = col.rsplit_once('_').map_or(col.as_str(), |(j, _)| j);
            let mut side = gait::Side::of_name(joint);
            if let Some(Some(left)) = (k == 0).then(|| mirrored[c].as_ref()) {
                channels.push(gait::Channel {
                    name: &names[k][c],
                    side: Some(gait::Side::Left),
                    values: left,
                });
                side = Some(gait::Side::Right);
            }
            channels.push(gait::Channel {
                name: &names[k][c],
                side,
                values: &values[k][c],
            });
        }
    }
    let curves = gait::normalise_cycles(time, &channels, &cycles.cycles, &settings)?;
    Ok(Ok(Cycles {
        events,
        cycles,
        curves,
    }))
}

/// A foot's side and its heel and toe trajectories.
type FootTrack = (gait::Side, Vec<[f64; 3]>, Vec<[f64; 3]>);

/// Without forces on the feet: Zeni et al. (2008) on the corrected kinematics — the pelvis
/// body's r_i, and on each foot (the child of a joint named `ankle*`) its model markers
/// farthest back and farthest forward along the foot's anatomical x̂ as heel and toe; the
/// walking direction the pelvis's mean anterior axis made horizontal (so that treadmill
/// trials work too).
fn marker_events(
    model: &Model,
    q: &[f64],
    time: &[f64],
    t: &GaitTables,
    up: nalgebra::Vector3<f64>,
) -> anyhow::Result<Result<Vec<gait::GaitEvent>, String>> {
    let none = |why: &str| {
        Ok(Err(format!(
            "no force on the feet, and {why}: no gait events"
        )))
    };
    let Some(pelvis) = t.joints.iter().find(|j| j.anatomy == gait::Anatomy::Ground) else {
        return none("no pelvis joined to the ground");
    };
    let (n, frames) = (model.n_coords(), time.len());
    let qref = model.reference_q();
    let nm = model.markers().len();
    let mut pos = vec![[0.0; 3]; nm];
    model.marker_positions(&qref, &mut pos);
    let mut feet = Vec::new();
    for j in t
        .joints
        .iter()
        .filter(|j| j.anatomy == gait::Anatomy::Ankle)
    {
        let (Some(side), Some(f)) = (
            gait::Side::of_name(&j.name),
            model.anatomical_frame(j.child, &qref),
        ) else {
            continue;
        };
        let along = |m: usize| nalgebra::Vector3::from(pos[m]).dot(&f.column(0));
        let on: Vec<usize> = (0..pos.len())
            .filter(|&m| matches!(model.markers()[m].attachments[..], [(b, _)] if b == j.child))
            .collect();
        let heel = on
            .iter()
            .copied()
            .min_by(|&a, &b| along(a).total_cmp(&along(b)));
        let toe = on
            .iter()
            .copied()
            .max_by(|&a, &b| along(a).total_cmp(&along(b)));
        if let (Some(h), Some(k)) = (heel, toe) {
            feet.push((side, h, k));
        }
    }
    if feet.is_empty() {
        return none("no foot markers");
    }
    // every marker in every frame once (frames × markers), then each foot's two tracks
    let mut all = vec![[0.0; 3]; frames * nm];
    for (k, row) in all.chunks_exact_mut(nm).enumerate() {
        model.marker_positions(&q[k * n..(k + 1) * n], row);
    }
    let track = |m: usize| -> Vec<[f64; 3]> { (0..frames).map(|k| all[k * nm + m]).collect() };
    let tracks: Vec<FootTrack> = feet
        .iter()
        .map(|&(s, h, k)| (s, track(h), track(k)))
        .collect();
    let o = model.bodies()[pelvis.child].offset;
    let pelvis_r: Vec<[f64; 3]> = (0..frames)
        .map(|k| [q[k * n + o], q[k * n + o + 1], q[k * n + o + 2]])
        .collect();
    let forward: nalgebra::Vector3<f64> = (0..frames)
        .filter_map(|k| model.anatomical_frame(pelvis.child, &q[k * n..(k + 1) * n]))
        .map(|f| nalgebra::Vector3::from(f.column(0)))
        .sum();
    let settings = gait::MarkerEventSettings {
        up: up.into(),
        direction: gait::WalkingDirection::Given(forward.into()),
        ..gait::MarkerEventSettings::default()
    };
    let foot_markers: Vec<gait::FootMarkers<'_>> = tracks
        .iter()
        .map(|(side, h, k)| gait::FootMarkers {
            side: *side,
            heel: h,
            toe: k,
        })
        .collect();
    Ok(Ok(gait::marker_events(
        time,
        &pelvis_r,
        &foot_markers,
        &settings,
    )?
    .events))
}

/// `gait_cycles.csv`: `side,channel,percent,mean,sd,n_cycles` (gait::CSV_HEADER), channels
/// named `<column>_deg`, `_Nm_per_kg`, `_W_per_kg`.
pub fn write_cycles(dir: &Path, c: &Cycles, inputs: &[&Path]) -> anyhow::Result<PathBuf> {
    let path = dir.join("gait_cycles.csv");
    let mut text = gait::CSV_HEADER.join(",");
    text.push('\n');
    for r in c.curves.rows() {
        let side = match r.side {
            gait::Side::Left => "left",
            gait::Side::Right => "right",
        };
        text.push_str(&format!("{side},{},{},", r.channel, r.percent));
        formats::number::push_number(&mut text, r.mean);
        text.push(',');
        formats::number::push_number(&mut text, r.sd);
        text.push_str(&format!(",{}\n", r.n_cycles));
    }
    crate::io::write_text(&path, &text, inputs)?;
    Ok(path)
}

/// report.json's `gait_cycles` section.
pub fn cycles_json(c: &Result<Cycles, String>) -> serde_json::Value {
    match c {
        Err(why) => serde_json::json!({"written": false, "reason": why}),
        Ok(c) => serde_json::json!({
            "written": true,
            "events": c.events,
            "cycles": c.cycles,
            "timing": c.cycles.timing(),
            "skipped": c.curves.skipped,
        }),
    }
}

/// The gait panels (`crate::gait_plots`) into `dir`: `gait_angles.svg` (deg),
/// `gait_moments.svg` (N·m/kg) and `gait_powers.svg` (W/kg) — rows hip, knee, ankle (and
/// the pelvis's angles), columns sagittal, frontal, transverse, left and right cycles' mean
/// ± SD, stance and swing split at the mean foot off.
pub fn write_panels(dir: &Path, c: &Cycles, inputs: &[&Path]) -> anyhow::Result<Vec<PathBuf>> {
    use crate::gait_plots::{gait_panel_svg, GaitCell, GaitRow};
    let have = |name: &str| c.curves.channels.iter().any(|ch| ch.channel == name);
    let cell = |joint: &str, part: &str, unit: &str| -> Option<GaitCell> {
        let (l, r) = (
            format!("{joint}_l_{part}{unit}"),
            format!("{joint}_r_{part}{unit}"),
        );
        let (l, r) = (have(&l).then_some(l), have(&r).then_some(r));
        (l.is_some() || r.is_some()).then(|| GaitCell {
            title: format!("{joint} {part}"),
            left: l,
            right: r,
        })
    };
    let central = |name: &str, unit: &str| -> Option<GaitCell> {
        let ch = format!("pelvis_{name}{unit}");
        have(&ch).then(|| GaitCell {
            title: format!("pelvis {name}"),
            left: Some(ch.clone()),
            right: Some(ch),
        })
    };
    let limb_rows = |unit: &str| -> Vec<GaitRow> {
        ["hip", "knee", "ankle"]
            .iter()
            .map(|j| GaitRow {
                name: j.to_string(),
                cells: ["flexion", "adduction", "rotation"].map(|p| cell(j, p, unit)),
            })
            .collect()
    };
    let mut angles = limb_rows("_deg");
    angles.push(GaitRow {
        name: "pelvis".into(),
        cells: ["tilt", "obliquity", "rotation"].map(|p| central(p, "_deg")),
    });
    let powers: Vec<GaitRow> = ["hip", "knee", "ankle"]
        .iter()
        .map(|j| GaitRow {
            name: j.to_string(),
            cells: [cell(j, "power", "_W_per_kg"), None, None],
        })
        .collect();
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let timing = c.cycles.timing();
    let mut files = Vec::new();
    for (file, title, unit, rows) in [
        ("gait_angles.svg", "joint angles", "angle (deg)", angles),
        (
            "gait_moments.svg",
            "joint moments",
            "moment (N·m/kg)",
            limb_rows("_Nm_per_kg"),
        ),
        ("gait_powers.svg", "joint powers", "power (W/kg)", powers),
    ] {
        let svg = gait_panel_svg(title, unit, &rows, &c.curves, &timing, (360, 240))?;
        let path = dir.join(file);
        crate::io::write_text(&path, &svg, inputs)?;
        files.push(path);
    }
    Ok(files)
}
