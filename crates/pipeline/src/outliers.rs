//! Two checks on the markers before anything is fitted (issue 23 §3), both from the
//! distances between markers of one rigid body, which a rigid model keeps constant:
//!
//! * **Units.** For every pair (m, n) of placed markers on one body, the trial's median
//!   distance d̃_mn (over the frames where both are seen) against the model's distance D_mn in
//!   its reference configuration. The median of d̃_mn / D_mn over the pairs with D_mn ≥
//!   [`UNIT_CHECK_MIN_DISTANCE_M`] must lie in [1/[`UNIT_RATIO_LIMIT`], [`UNIT_RATIO_LIMIT`]];
//!   outside it the trial is refused ([`PipelineError::MarkerScale`]) — a factor of 10, 100 or
//!   1000 is a unit the file's header misstates, anything else a model that is not the
//!   subject's.
//! * **Gross outliers.** In each frame, marker m is an outlier when, for *every* marker n
//!   sharing a body with it and seen in that frame, |d_mn(t) − d̃_mn| > τ_mn with
//!   τ_mn = max(`floor_m`, `mad_factor` · 1.4826 · MAD_mn), MAD_mn the median absolute
//!   deviation of d_mn over the trial (robust: a minority of bad frames moves neither d̃ nor
//!   the MAD). "Every" keeps the good partners of a bad marker from being blamed. A pair
//!   that is off while neither of its markers is off with every partner (a body with two
//!   markers; or a displaced marker that happens to keep its distance to one partner —
//!   it landed on the sphere about that partner) has one of its two markers moved: the one
//!   that jumped from its own neighbouring frames is blamed — its temporal deviation
//!   e_m(t) = |x_m(t) − ½(x_m(t−1) + x_m(t+1))| (or |x_m(t) − x_m(t±1)| at a trial end or
//!   beside a gap) more than [`TEMPORAL_RATIO`] times the other's — and both when neither
//!   stands out (nothing tells which one moved). The outlier's sample becomes a gap (NaN)
//!   before the gaps are filled, and is reported with its marker and frames.
//!
//! A marker with no partner on its bodies (a body with one marker) cannot be checked.

use crate::settings::OutlierSettings;
use crate::PipelineError;
use natcoord::Model;
use serde::Serialize;

/// The model distances below which a pair does not enter the unit check, m (short pairs'
/// ratios carry the markers' placement error more than their unit).
pub const UNIT_CHECK_MIN_DISTANCE_M: f64 = 0.05;

/// The largest factor, either way, between the trial's marker distances and the model's
/// before the trial is refused (dimensionless).
pub const UNIT_RATIO_LIMIT: f64 = 2.0;

/// How many times larger one marker's temporal deviation must be than its partner's for an
/// off pair to be blamed on it alone (module docs).
pub const TEMPORAL_RATIO: f64 = 2.0;

/// The samples of one marker treated as gaps because they were gross outliers.
#[derive(Clone, Debug, Serialize)]
pub struct MarkerOutliers {
    /// Marker name.
    pub marker: String,
    /// The frames (0-based) whose sample was removed.
    pub frames: Vec<usize>,
}

/// The screened markers (`None`: nothing removed) and the removed samples, per marker.
type Screened = (Option<Vec<[f64; 3]>>, Vec<MarkerOutliers>);

/// A pair of markers on one body: indices into the model's markers.
#[derive(Clone, Copy)]
struct Pair {
    m: usize,
    n: usize,
}

/// Every pair of distinct markers sharing a body (each pair once).
fn pairs(model: &Model) -> Vec<Pair> {
    let nm = model.markers().len();
    let bodies = |k: usize| model.markers()[k].attachments.iter().map(|a| a.0);
    let mut out = Vec::new();
    for m in 0..nm {
        for n in m + 1..nm {
            if bodies(m).any(|b| bodies(n).any(|c| c == b)) {
                out.push(Pair { m, n });
            }
        }
    }
    out
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Median of `v` (reordered); NaN when empty.
fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let k = v.len() / 2;
    let (_, x, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    *x
}

/// One pair's median distance over the frames where both markers are seen, and the median
/// absolute deviation from it (NaN when never seen together).
struct PairStats {
    median: f64,
    mad: f64,
}

fn pair_distance(markers: &[[f64; 3]], nm: usize, k: usize, p: Pair) -> f64 {
    distance(&markers[k * nm + p.m], &markers[k * nm + p.n])
}

fn pair_stats(markers: &[[f64; 3]], nm: usize, frames: usize, p: Pair) -> PairStats {
    let mut seen: Vec<f64> = (0..frames)
        .map(|k| pair_distance(markers, nm, k, p))
        .filter(|x| x.is_finite())
        .collect();
    let med = median(&mut seen);
    for x in seen.iter_mut() {
        *x = (*x - med).abs();
    }
    PairStats {
        median: med,
        mad: median(&mut seen),
    }
}

/// The unit check (module docs): `Err(MarkerScale)` when the trial's distances are off the
/// model's by more than [`UNIT_RATIO_LIMIT`]; `Ok` when they agree or no pair can tell.
fn check_scale(model: &Model, ps: &[Pair], stats: &[PairStats]) -> Result<(), PipelineError> {
    let mut reference = vec![[0.0; 3]; model.markers().len()];
    model.marker_positions(&model.reference_q(), &mut reference);
    let mut ratios: Vec<f64> = ps
        .iter()
        .zip(stats)
        .filter_map(|(p, s)| {
            let big = distance(&reference[p.m], &reference[p.n]);
            (big.is_finite() && big >= UNIT_CHECK_MIN_DISTANCE_M && s.median.is_finite())
                .then(|| s.median / big)
        })
        .collect();
    let pairs = ratios.len();
    let ratio = median(&mut ratios);
    if pairs > 0 && !(1.0 / UNIT_RATIO_LIMIT..=UNIT_RATIO_LIMIT).contains(&ratio) {
        return Err(PipelineError::MarkerScale { ratio, pairs });
    }
    Ok(())
}

/// Runs both checks on `markers` (frames × model markers, m, NaN = missing): refuses a
/// trial at the wrong scale, and returns the markers with the outliers' samples emptied
/// (`None`: nothing removed) and what was removed, per marker.
pub(crate) fn screen_markers(
    model: &Model,
    markers: &[[f64; 3]],
    frames: usize,
    settings: &OutlierSettings,
) -> Result<Screened, PipelineError> {
    let nm = model.markers().len();
    let ps = pairs(model);
    let stats: Vec<PairStats> = ps
        .iter()
        .map(|&p| pair_stats(markers, nm, frames, p))
        .collect();
    check_scale(model, &ps, &stats)?;
    if !settings.enabled {
        return Ok((None, Vec::new()));
    }
    // per frame and marker: (partners seen, partners off)
    let mut seen = vec![0u16; frames * nm];
    let mut off = vec![0u16; frames * nm];
    for (&p, s) in ps.iter().zip(&stats) {
        let tau = settings.floor_m.max(settings.mad_factor * 1.4826 * s.mad);
        for k in 0..frames {
            let d = pair_distance(markers, nm, k, p);
            if !d.is_finite() {
                continue;
            }
            let bad = u16::from((d - s.median).abs() > tau);
            for m in [p.m, p.n] {
                seen[k * nm + m] = seen[k * nm + m].saturating_add(1);
                off[k * nm + m] = off[k * nm + m].saturating_add(bad);
            }
        }
    }
    let mut out: Vec<bool> = (0..frames * nm)
        .map(|i| seen[i] > 0 && off[i] == seen[i])
        .collect();
    blame_lone_pairs(markers, nm, frames, &ps, &stats, settings, &mut out);
    let mut report: Vec<MarkerOutliers> = Vec::new();
    let mut cleaned: Option<Vec<[f64; 3]>> = None;
    for m in 0..nm {
        let frames_out: Vec<usize> = (0..frames).filter(|&k| out[k * nm + m]).collect();
        if frames_out.is_empty() {
            continue;
        }
        let c = cleaned.get_or_insert_with(|| markers.to_vec());
        for &k in &frames_out {
            c[k * nm + m] = [f64::NAN; 3];
        }
        report.push(MarkerOutliers {
            marker: model.markers()[m].name.clone(),
            frames: frames_out,
        });
    }
    Ok((cleaned, report))
}

/// The off pairs of which neither marker is off with every partner: the marker that jumped
/// from its own neighbouring frames is marked in `out` (frames × markers), or both when
/// neither stands out (module docs).
fn blame_lone_pairs(
    markers: &[[f64; 3]],
    nm: usize,
    frames: usize,
    ps: &[Pair],
    stats: &[PairStats],
    settings: &OutlierSettings,
    out: &mut [bool],
) {
    let mut blamed = Vec::new();
    for (&p, s) in ps.iter().zip(stats) {
        let tau = settings.floor_m.max(settings.mad_factor * 1.4826 * s.mad);
        for k in 0..frames {
            let d = pair_distance(markers, nm, k, p);
            if !(d.is_finite() && (d - s.median).abs() > tau) {
                continue;
            }
            if out[k * nm + p.m] || out[k * nm + p.n] {
                continue;
            }
            let (em, en) = (
                temporal_deviation(markers, nm, frames, k, p.m),
                temporal_deviation(markers, nm, frames, k, p.n),
            );
            if em > TEMPORAL_RATIO * en {
                blamed.push(k * nm + p.m);
            } else if en > TEMPORAL_RATIO * em {
                blamed.push(k * nm + p.n);
            } else {
                blamed.extend([k * nm + p.m, k * nm + p.n]);
            }
        }
    }
    for i in blamed {
        out[i] = true;
    }
}

/// e_m(k) = |x_m(k) − ½(x_m(k−1) + x_m(k+1))|, or |x_m(k) − x_m(k±1)| with one neighbour
/// seen; 0 with none (module docs).
fn temporal_deviation(markers: &[[f64; 3]], nm: usize, frames: usize, k: usize, m: usize) -> f64 {
    let at = |f: usize| {
        let x = markers[f * nm + m];
        x.iter().all(|v| v.is_finite()).then_some(x)
    };
    let before = k.checked_sub(1).and_then(at);
    let after = (k + 1 < frames).then(|| at(k + 1)).flatten();
    let x = markers[k * nm + m];
    match (before, after) {
        (Some(a), Some(b)) => distance(&x, &[0, 1, 2].map(|i| 0.5 * (a[i] + b[i]))),
        (Some(a), None) | (None, Some(a)) => distance(&x, &a),
        (None, None) => 0.0,
    }
}
