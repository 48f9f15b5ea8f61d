//! External loads onto the model's bodies, never silently: the column groups of a force
//! table (`<group>_vx _vy _vz`, `<group>_px _py _pz`, optional free moment) mapped to bodies
//! by the model file's `forces[]`, by an OpenSim ExternalLoads XML, or automatically (each
//! contact to the candidate body whose segment is nearest the centre of pressure), each
//! mapping recorded ([`ForceRecord`]) and every input without effect warned about.

use crate::InputError;
use invdyn::ExternalForceSeries;
use natcoord::{MarkerMap, Model};
use std::path::PathBuf;

/// How the external forces of a trial are read and mapped ([`crate::load_trial_with`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// A force file (MOT/STO, or CSV). None: a C3D's force platforms, if any, or the
    /// `<datafile>` of `external_loads`.
    pub forces: Option<PathBuf>,
    /// An OpenSim ExternalLoads XML: which column groups act on which body, instead of the
    /// model file's `forces[]`.
    pub external_loads: Option<PathBuf>,
    /// Automatic assignment of every column group (a MOT's groups or a C3D's plates), per
    /// contact, to the nearest of these bodies (empty: the bodies of the model's `forces[]`,
    /// or the bodies no joint hangs from). None: no automatic assignment.
    pub assign: Option<Vec<usize>>,
    /// The offset removal of a C3D's force platforms. None: the default,
    /// [`formats::c3d::Baseline::Quietest`]; an explicit choice without platforms is an error.
    pub baseline: Option<formats::c3d::Baseline>,
    /// Vertical force, N, from which a plate or a force group counts as loaded.
    pub threshold_n: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            forces: None,
            external_loads: None,
            assign: None,
            baseline: None,
            threshold_n: formats::PlatformOptions::default().threshold_n,
        }
    }
}

impl LoadOptions {
    /// Checks the options on their own (the threshold, exclusive choices).
    pub fn validate(&self) -> Result<(), InputError> {
        let bad = |why: String| Err(InputError::Options { why });
        if !(self.threshold_n.is_finite() && self.threshold_n >= 0.0) {
            return bad(format!(
                "the load threshold must be a finite number ≥ 0 N (got {})",
                self.threshold_n
            ));
        }
        if let (Some(x), Some(_)) = (&self.external_loads, &self.assign) {
            return bad(format!(
                "the external loads file {} assigns the forces to bodies; automatic \
                 assignment (--assign-platforms) cannot be used with it",
                x.display()
            ));
        }
        Ok(())
    }

    /// The platform options of a C3D (default baseline: the quietest stretch).
    pub fn platform_options(&self) -> formats::PlatformOptions {
        formats::PlatformOptions {
            threshold_n: self.threshold_n,
            baseline: self
                .baseline
                .clone()
                .unwrap_or(formats::c3d::Baseline::Quietest),
        }
    }
}

/// What decided the body of a force series.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "by", rename_all = "snake_case")]
pub enum AssignedBy {
    /// The model file's `forces[]` entry of that name.
    ModelFile,
    /// An `<ExternalForce>` of an ExternalLoads file.
    ExternalLoads {
        /// The XML file.
        file: String,
        /// The `<ExternalForce>`'s name.
        force: String,
        /// Its line.
        line: usize,
    },
    /// Automatic assignment: the contacts given to this body.
    Automatic {
        /// The contacts.
        contacts: Vec<Contact>,
    },
}

/// One contact (a loaded interval of a column group) and the body it was given to.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Contact {
    /// First and last sample time, s.
    pub start_s: f64,
    /// Last sample time, s.
    pub end_s: f64,
    /// The body.
    pub body: String,
    /// Samples of the contact (its loaded core and the ramps either side).
    pub samples: usize,
    /// Of the loaded samples with a candidate in view, the share nearest to `body`.
    pub share: f64,
    /// The mean horizontal distance from the centre of pressure to the body's segment, m.
    pub mean_distance_m: f64,
    /// Another body was nearest for at least [`TWO_FEET_SHARE`] of the samples: the contact
    /// may land on two feet at once.
    pub two_feet: Option<String>,
}

/// The share of a contact's samples nearest to a second body from which it is flagged.
pub const TWO_FEET_SHARE: f64 = 0.1;

/// Which columns of the force table went to which body, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ForceRecord {
    /// The series (`<group>`, or `<group>:<body>` when assigned automatically).
    pub series: String,
    /// The column group.
    pub group: String,
    /// The body.
    pub body: String,
    /// The columns read: force, point, free moment (when present).
    pub columns: Vec<String>,
    /// What decided the body.
    #[serde(flatten)]
    pub assigned_by: AssignedBy,
}

/// The columns of one force group of a table.
pub(crate) struct Group<'t> {
    pub(crate) name: String,
    force: [&'t [f64]; 3],
    point: [&'t [f64]; 3],
    torque: Option<[&'t [f64]; 3]>,
    pub(crate) columns: Vec<String>,
}

impl<'t> Group<'t> {
    /// The group from explicit column names; Err(the missing columns).
    pub(crate) fn of(
        table: &'t formats::Table,
        name: &str,
        force: &[String; 3],
        point: &[String; 3],
        torque: Option<&[String; 3]>,
    ) -> Result<Group<'t>, Vec<String>> {
        let mut missing = Vec::new();
        let mut get = |c: &String| {
            table.column(c).unwrap_or_else(|| {
                missing.push(c.clone());
                &[]
            })
        };
        let f = [get(&force[0]), get(&force[1]), get(&force[2])];
        let p = [get(&point[0]), get(&point[1]), get(&point[2])];
        let t = torque.map(|t| [get(&t[0]), get(&t[1]), get(&t[2])]);
        if !missing.is_empty() {
            return Err(missing);
        }
        let mut columns: Vec<String> = force.iter().chain(point).cloned().collect();
        columns.extend(torque.into_iter().flatten().cloned());
        Ok(Group {
            name: name.to_string(),
            force: f,
            point: p,
            torque: t,
            columns,
        })
    }

    /// The group `name` in kinecon's naming (`<name>_vx …`, the free moment of
    /// [`torque_columns`]); Err(the missing columns), or a partial free moment.
    pub(crate) fn named(
        table: &'t formats::Table,
        name: &str,
        file: &str,
    ) -> Result<Result<Group<'t>, Vec<String>>, InputError> {
        let xyz = |s: &str| [0, 1, 2].map(|i| format!("{name}_{s}{}", ["x", "y", "z"][i]));
        let tq = torque_columns(table, name);
        let torque = match tq {
            [Some(_), Some(_), Some(_)] => Some(torque_names(table, name)),
            [None, None, None] => None,
            _ => {
                return Err(InputError::PartialTorque {
                    file: file.to_string(),
                    force: name.to_string(),
                })
            }
        };
        Ok(Group::of(
            table,
            name,
            &xyz("v"),
            &xyz("p"),
            torque.as_ref(),
        ))
    }

    fn force_at(&self, s: usize) -> [f64; 3] {
        self.force.map(|c| c[s])
    }

    fn point_at(&self, s: usize) -> [f64; 3] {
        self.point.map(|c| c[s])
    }

    /// The whole group as one series on `body`.
    pub(crate) fn series(&self, name: &str, body: usize, time: &[f64]) -> ExternalForceSeries {
        let n = time.len();
        ExternalForceSeries {
            name: name.to_string(),
            body,
            time: time.to_vec(),
            force: (0..n).map(|s| self.force_at(s)).collect(),
            point: (0..n).map(|s| self.point_at(s)).collect(),
            torque: match self.torque {
                Some(t) => (0..n).map(|s| t.map(|c| c[s])).collect(),
                None => Vec::new(),
            },
        }
    }
}

/// The free-moment columns of the force group `name`: `<name>_torque_x _y _z`, or, when the
/// file has none of those and `name` ends in `force`, OpenSim's naming, where the group
/// `ground_force_` has its moments in `ground_torque_x _y _z` (and `1_ground_force_` in
/// `1_ground_torque_*`; subject01_walk1_grf.mot, its ExternalLoads XML's torque_identifier).
pub(crate) fn torque_columns<'t>(table: &'t formats::Table, name: &str) -> [Option<&'t [f64]>; 3] {
    torque_names(table, name).map(|c| table.column(&c))
}

/// The names [`torque_columns`] reads.
fn torque_names(table: &formats::Table, name: &str) -> [String; 3] {
    let by = |prefix: &str| ["x", "y", "z"].map(|c| format!("{prefix}_{c}"));
    let own = by(&format!("{name}_torque"));
    match name.strip_suffix("force") {
        Some(stem) if own.iter().all(|c| table.column(c).is_none()) => by(&format!("{stem}torque")),
        _ => own,
    }
}

/// Every force group of a table in column order: the prefixes `P` with `P_vx _vy _vz` and
/// `P_px _py _pz` all present.
pub fn table_groups(table: &formats::Table) -> Vec<String> {
    table
        .labels
        .iter()
        .filter_map(|l| l.strip_suffix("_vx"))
        .filter(|p| {
            ["vy", "vz", "px", "py", "pz"]
                .iter()
                .all(|s| table.column(&format!("{p}_{s}")).is_some())
        })
        .map(String::from)
        .collect()
}

/// The default candidates of automatic assignment: the bodies of the model's `forces[]`
/// (in order, once each), or else the feet: the bodies no joint hangs from whose lowest
/// point in the reference configuration is in the lowest quarter of the model's height.
pub fn default_candidates(model: &Model) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for f in model.forces() {
        if !out.contains(&f.body) {
            out.push(f.body);
        }
    }
    if !out.is_empty() {
        return out;
    }
    let g = model.gravity();
    let low = |b: &natcoord::Body| {
        let r = &b.reference;
        let h = |o: usize| -(r[o] * g[0] + r[o + 1] * g[1] + r[o + 2] * g[2]);
        h(0).min(h(3))
    };
    let high = |b: &natcoord::Body| {
        let r = &b.reference;
        let h = |o: usize| -(r[o] * g[0] + r[o + 1] * g[1] + r[o + 2] * g[2]);
        h(0).max(h(3))
    };
    let bodies = model.bodies();
    let bottom = bodies.iter().map(low).fold(f64::INFINITY, f64::min);
    let top = bodies.iter().map(high).fold(f64::NEG_INFINITY, f64::max);
    (0..bodies.len())
        .filter(|&b| !model.joints().iter().any(|j| j.parent == Some(b)))
        .filter(|&b| low(&bodies[b]) <= bottom + 0.25 * (top - bottom))
        .collect()
}

/// A body's segment in one frame: its proximal and distal points (None: not in view).
type Segment = Option<([f64; 3], [f64; 3])>;

/// The candidate bodies' segments in the marker frames, measured from the markers (the
/// linear or rigid fit of each body; a body the fit misses in a frame falls back on its
/// present markers' mean), computed once per frame asked for.
pub(crate) struct Segments<'m> {
    model: &'m Model,
    map: MarkerMap,
    markers: &'m [[f64; 3]],
    marker_time: &'m [f64],
    candidates: Vec<usize>,
    up: [f64; 3],
    cache: Vec<Option<Vec<Segment>>>,
}

impl<'m> Segments<'m> {
    pub(crate) fn new(
        model: &'m Model,
        markers: &'m [[f64; 3]],
        marker_time: &'m [f64],
        candidates: Vec<usize>,
    ) -> Segments<'m> {
        let g = model.gravity();
        let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt().max(1e-12);
        Segments {
            model,
            map: MarkerMap::new(model),
            markers,
            marker_time,
            candidates,
            up: [-g[0] / gn, -g[1] / gn, -g[2] / gn],
            cache: vec![None; marker_time.len()],
        }
    }

    /// The up direction (against gravity).
    pub(crate) fn up(&self) -> [f64; 3] {
        self.up
    }

    /// The candidate bodies.
    pub(crate) fn candidates(&self) -> &[usize] {
        &self.candidates
    }

    /// The marker frame nearest in time to `t`.
    fn frame(&self, t: f64) -> Option<usize> {
        let n = self.marker_time.len();
        if n == 0 {
            return None;
        }
        let k = self.marker_time.partition_point(|&x| x < t).min(n - 1);
        Some(
            if k > 0 && (t - self.marker_time[k - 1]) < (self.marker_time[k] - t) {
                k - 1
            } else {
                k
            },
        )
    }

    /// The segments (proximal, distal point) of the candidates in frame `fr`.
    fn of_frame(&mut self, fr: usize) -> &[Segment] {
        if self.cache[fr].is_none() {
            let (model, nm) = (self.model, self.model.markers().len());
            let row = &self.markers[fr * nm..(fr + 1) * nm];
            let mut q = vec![f64::NAN; model.n_coords()];
            let mut fits = vec![natcoord::BodyFit::Missing; model.bodies().len()];
            self.map.measured_coordinates(model, row, &mut q, &mut fits);
            let segs = self
                .candidates
                .iter()
                .map(|&b| {
                    let o = model.bodies()[b].offset;
                    let p = [q[o], q[o + 1], q[o + 2]];
                    let d = [q[o + 3], q[o + 4], q[o + 5]];
                    if p.iter().chain(&d).all(|x| x.is_finite()) {
                        return Some((p, d));
                    }
                    mean_of(self.map.per_body[b].iter().map(|(m, _)| row[*m])).map(|c| (c, c))
                })
                .collect();
            self.cache[fr] = Some(segs);
        }
        self.cache[fr].as_deref().unwrap_or(&[])
    }

    /// The candidate (index into the candidates) whose segment is horizontally nearest to
    /// the point `p` at time `t`, with its distance (None: no candidate in view).
    pub(crate) fn nearest(&mut self, t: f64, p: [f64; 3]) -> Option<(usize, f64)> {
        let fr = self.frame(t)?;
        let up = self.up;
        let segs = self.of_frame(fr);
        let mut best: Option<(usize, f64)> = None;
        for (i, s) in segs.iter().enumerate() {
            let Some((a, b)) = s else { continue };
            let d = horizontal_to_segment(up, p, *a, *b);
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        best
    }
}

/// The mean of the finite points (None when there is none).
fn mean_of(pts: impl Iterator<Item = [f64; 3]>) -> Option<[f64; 3]> {
    let (mut c, mut k) = ([0.0; 3], 0.0);
    for x in pts.filter(|x| x.iter().all(|v| v.is_finite())) {
        c = [c[0] + x[0], c[1] + x[1], c[2] + x[2]];
        k += 1.0;
    }
    (k > 0.0).then(|| c.map(|v| v / k))
}

/// The distance from `p` to the segment `a`–`b`, both projected on the plane normal to `up`.
fn horizontal_to_segment(up: [f64; 3], p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let flat = |v: [f64; 3]| {
        let h = v[0] * up[0] + v[1] * up[1] + v[2] * up[2];
        [v[0] - h * up[0], v[1] - h * up[1], v[2] - h * up[2]]
    };
    let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let ab = flat([b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
    let ap = flat([p[0] - a[0], p[1] - a[1], p[2] - a[2]]);
    let l2 = dot(ab, ab);
    let s = if l2 > 0.0 {
        (dot(ap, ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ap[0] - s * ab[0], ap[1] - s * ab[1], ap[2] - s * ab[2]];
    dot(d, d).sqrt()
}

/// The contacts of a group: maximal runs of samples whose vertical force (along `up`) is at
/// least `threshold_n` with a finite point (the loaded core), each widened over the
/// adjacent samples that still carry a force (the ramps below the threshold). Returns the
/// (core, whole) sample ranges and the number of samples with a force outside every contact.
fn contacts(g: &Group<'_>, n: usize, up: [f64; 3], threshold_n: f64) -> (Vec<Span>, usize) {
    let carries = |s: usize| {
        let f = g.force_at(s);
        f.iter().any(|x| *x != 0.0)
            && f.iter().all(|x| x.is_finite())
            && g.point_at(s).iter().all(|x| x.is_finite())
    };
    let loaded = |s: usize| {
        let f = g.force_at(s);
        carries(s) && f[0] * up[0] + f[1] * up[1] + f[2] * up[2] >= threshold_n
    };
    let mut spans: Vec<Span> = Vec::new();
    let mut s = 0;
    while s < n {
        if !loaded(s) {
            s += 1;
            continue;
        }
        let a = s;
        while s < n && loaded(s) {
            s += 1;
        }
        let floor = spans.last().map_or(0, |p| p.whole.1);
        let mut lo = a;
        while lo > floor && carries(lo - 1) {
            lo -= 1;
        }
        let mut hi = s;
        while hi < n && carries(hi) && !loaded(hi) {
            hi += 1;
        }
        spans.push(Span {
            core: (a, s),
            whole: (lo, hi),
        });
        s = hi;
    }
    let inside = |s: usize| spans.iter().any(|p| p.whole.0 <= s && s < p.whole.1);
    let stray = (0..n).filter(|&s| carries(s) && !inside(s)).count();
    (spans, stray)
}

/// A contact's sample ranges `[start, end)`: the loaded core and the whole contact.
struct Span {
    core: (usize, usize),
    whole: (usize, usize),
}

/// What automatic assignment gave: the series, their records and the warnings.
pub(crate) struct Assigned {
    pub(crate) series: Vec<ExternalForceSeries>,
    pub(crate) records: Vec<ForceRecord>,
    pub(crate) warnings: Vec<String>,
}

/// Every group of `groups` assigned per contact to the candidate whose segment is nearest
/// the centre of pressure (the most samples of the loaded core; flagged when a second body
/// has [`TWO_FEET_SHARE`] of them). One series per (group, body), named `<group>:<body>`,
/// zero force outside that body's contacts. `file` names the table in warnings.
pub(crate) fn assign_contacts(
    model: &Model,
    groups: &[Group<'_>],
    time: &[f64],
    segments: &mut Segments<'_>,
    threshold_n: f64,
    file: &str,
) -> Assigned {
    let mut out = Assigned {
        series: Vec::new(),
        records: Vec::new(),
        warnings: Vec::new(),
    };
    let names = |b: usize| model.bodies()[b].name.clone();
    for g in groups {
        let (spans, stray) = contacts(g, time.len(), segments.up(), threshold_n);
        if stray > 0 {
            out.warnings.push(format!(
                "{file}: {stray} sample(s) of {} carry a force below the {threshold_n} N \
                 threshold outside every contact: they are given to no body",
                g.name
            ));
        }
        // per candidate: its series and contacts
        let nc = segments.candidates().len();
        let mut per: Vec<Option<(ExternalForceSeries, Vec<Contact>)>> = vec![None; nc];
        for sp in &spans {
            let (t0, t1) = (time[sp.whole.0], time[sp.whole.1 - 1]);
            let Some((win, contact, warning)) = decide(model, g, sp, time, segments) else {
                out.warnings.push(format!(
                    "{file}: the contact of {} at {t0:.3}–{t1:.3} s has no candidate body in \
                     view (their markers are missing): its force is given to no body",
                    g.name
                ));
                continue;
            };
            out.warnings.extend(warning.map(|w| format!("{file}: {w}")));
            let body = segments.candidates()[win];
            let (ser, list) = per[win].get_or_insert_with(|| {
                let mut s = g.series(&format!("{}:{}", g.name, names(body)), body, time);
                s.force.fill([0.0; 3]);
                s.torque.fill([0.0; 3]);
                (s, Vec::new())
            });
            for s in sp.whole.0..sp.whole.1 {
                ser.force[s] = g.force_at(s);
                if let Some(t) = g.torque {
                    ser.torque[s] = t.map(|c| c[s]);
                }
            }
            list.push(contact);
        }
        for (i, entry) in per.into_iter().enumerate() {
            let Some((ser, list)) = entry else { continue };
            out.records.push(ForceRecord {
                series: ser.name.clone(),
                group: g.name.clone(),
                body: names(segments.candidates()[i]),
                columns: g.columns.clone(),
                assigned_by: AssignedBy::Automatic { contacts: list },
            });
            out.series.push(ser);
        }
    }
    out
}

/// The body of one contact: the candidate nearest for the most samples of its loaded core
/// (index into the candidates), the contact's record and, when a second body is nearest
/// for [`TWO_FEET_SHARE`] of them, the warning. None: no candidate in view.
fn decide(
    model: &Model,
    g: &Group<'_>,
    sp: &Span,
    time: &[f64],
    segments: &mut Segments<'_>,
) -> Option<(usize, Contact, Option<String>)> {
    let nc = segments.candidates().len();
    let mut votes = vec![(0usize, 0.0f64); nc];
    for (s, &t) in time.iter().enumerate().take(sp.core.1).skip(sp.core.0) {
        if let Some((i, d)) = segments.nearest(t, g.point_at(s)) {
            votes[i].0 += 1;
            votes[i].1 += d;
        }
    }
    let seen = votes.iter().map(|v| v.0).sum::<usize>() as f64;
    let win = (0..nc)
        .filter(|&i| votes[i].0 > 0)
        .max_by_key(|&i| votes[i].0)?;
    let name = |i: usize| model.bodies()[segments.candidates()[i]].name.clone();
    let second = (0..nc)
        .filter(|&i| i != win)
        .max_by_key(|&i| votes[i].0)
        .filter(|&i| votes[i].0 as f64 >= TWO_FEET_SHARE * seen);
    let (t0, t1) = (time[sp.whole.0], time[sp.whole.1 - 1]);
    let contact = Contact {
        start_s: t0,
        end_s: t1,
        body: name(win),
        samples: sp.whole.1 - sp.whole.0,
        share: votes[win].0 as f64 / seen,
        mean_distance_m: votes[win].1 / votes[win].0 as f64,
        two_feet: second.map(name),
    };
    let warning = second.map(|i| {
        format!(
            "the contact of {} at {t0:.3}–{t1:.3} s may land on two feet at once: {} is \
             nearest for {:.0} % of it, {} for {:.0} %; all of it is applied to {}",
            g.name,
            contact.body,
            100.0 * contact.share,
            name(i),
            100.0 * votes[i].0 as f64 / seen,
            contact.body
        )
    });
    Some((win, contact, warning))
}

/// Series and records of a mapping.
pub(crate) type Mapped = (Vec<ExternalForceSeries>, Vec<ForceRecord>);

/// The model file's `forces[]` from a table (see [`crate::ExternalForcesExt::from_table`]).
pub(crate) fn by_model(
    model: &Model,
    table: &formats::Table,
    time: &[f64],
    file: &str,
) -> Result<Mapped, InputError> {
    let (mut series, mut records, mut missing) = (Vec::new(), Vec::new(), Vec::new());
    for f in model.forces() {
        match Group::named(table, &f.name, file)? {
            Ok(g) => {
                series.push(g.series(&f.name, f.body, time));
                records.push(ForceRecord {
                    series: f.name.clone(),
                    group: f.name.clone(),
                    body: model.bodies()[f.body].name.clone(),
                    columns: g.columns,
                    assigned_by: AssignedBy::ModelFile,
                });
            }
            Err(m) => missing.extend(m),
        }
    }
    if !missing.is_empty() {
        return Err(InputError::MissingForceColumns {
            file: file.to_string(),
            missing,
            available: table.labels.clone(),
        });
    }
    Ok((series, records))
}

/// The forces of an ExternalLoads file from a table: each enabled `<ExternalForce>` on its
/// `applied_to_body` (a body the model lacks is an error listing the model's bodies; a
/// column it names that the table lacks, an error naming both files). A disabled force is
/// a warning.
pub(crate) fn by_external_loads(
    model: &Model,
    table: &formats::Table,
    time: &[f64],
    (xml, xml_file): (&formats::external_loads::ExternalLoads, &str),
    file: &str,
    warnings: &mut Vec<String>,
) -> Result<Mapped, InputError> {
    let (mut series, mut records) = (Vec::new(), Vec::new());
    for f in &xml.forces {
        if f.disabled {
            warnings.push(format!(
                "{xml_file}, line {}: ExternalForce `{}` is disabled (isDisabled true): its \
                 columns are not applied",
                f.line, f.name
            ));
            continue;
        }
        let body = model
            .body_index(&f.body)
            .ok_or_else(|| InputError::UnknownBody {
                file: xml_file.to_string(),
                line: f.line,
                force: f.name.clone(),
                body: f.body.clone(),
                bodies: model.bodies().iter().map(|b| b.name.clone()).collect(),
            })?;
        let group = f.group();
        let g = Group::of(
            table,
            &group,
            &f.force_columns,
            &f.point_columns,
            f.torque_columns.as_ref(),
        )
        .map_err(|missing| InputError::MissingForceColumns {
            file: format!(
                "{file} (columns named by {xml_file}, ExternalForce `{}`)",
                f.name
            ),
            missing,
            available: table.labels.clone(),
        })?;
        series.push(g.series(&group, body, time));
        records.push(ForceRecord {
            series: group.clone(),
            group,
            body: f.body.clone(),
            columns: g.columns,
            assigned_by: AssignedBy::ExternalLoads {
                file: xml_file.to_string(),
                force: f.name.clone(),
                line: f.line,
            },
        });
    }
    Ok((series, records))
}

/// Warnings on a mapped force table: its column groups that no record uses (`by` says what
/// maps them), and trial frames outside its time span (they get no force).
pub(crate) fn coverage_warnings(
    table: &formats::Table,
    records: &[ForceRecord],
    (time, trial_time): (&[f64], &[f64]),
    (file, by): (&str, &str),
    warnings: &mut Vec<String>,
) {
    let unused: Vec<String> = table_groups(table)
        .into_iter()
        .filter(|g| !records.iter().any(|r| &r.group == g))
        .collect();
    if !unused.is_empty() {
        warnings.push(format!(
            "{file}: column group(s) {} match no force of {by}: not applied",
            unused.join(", ")
        ));
    }
    if records.is_empty() {
        return;
    }
    warnings.extend(uncovered_frames_warning(time, trial_time, file));
}

/// The warning for force samples at `time` (read from `file`) that do not cover the trial's
/// frames at `trial_time`: those outside get no external force. `None` when every frame is
/// covered or there are no samples.
pub(crate) fn uncovered_frames_warning(
    time: &[f64],
    trial_time: &[f64],
    file: &str,
) -> Option<String> {
    let (&t0, &t1) = (time.first()?, time.last()?);
    let eps = 1e-9 * (t1 - t0).abs().max(1e-9);
    let outside: Vec<f64> = trial_time
        .iter()
        .copied()
        .filter(|&t| t < t0 - eps || t > t1 + eps)
        .collect();
    let (a, b) = (outside.first()?, outside.last()?);
    Some(format!(
        "{file} covers {t0} s to {t1} s, the trial {} s to {} s: {} of its {} frames \
         (between {a} s and {b} s) get no external force",
        trial_time[0],
        trial_time[trial_time.len() - 1],
        outside.len(),
        trial_time.len()
    ))
}
