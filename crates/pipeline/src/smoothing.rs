//! Smoothing and differentiation of frames × n arrays, channel by channel: the
//! maximum-likelihood smoothing spline (positions, rates and accelerations from the spline
//! itself) or the zero-phase Butterworth filter followed by finite differences.

use crate::outcome::{ChannelSmoothing, Kinematics};
use crate::settings::Smoother;
use crate::PipelineError;
use natcoord::Model;
use rayon::prelude::*;

pub(crate) fn coordinate_names(model: &Model) -> Vec<String> {
    model
        .bodies()
        .iter()
        .flat_map(|b| {
            natcoord::COORD_NAMES
                .iter()
                .map(move |c| format!("{}_{c}", b.name))
        })
        .collect()
}

/// Smooths every coordinate of `q` (frames × n): returns (q, q̇, q̈) and per-channel info.
pub(crate) fn smooth_all(
    q: &[f64],
    n: usize,
    dt: f64,
    rate: f64,
    smoother: &Smoother,
    names: &[String],
) -> Result<(Kinematics, Vec<ChannelSmoothing>), PipelineError> {
    let mut r = smooth_blocks(&[q], n, dt, rate, smoother, names)?;
    Ok(r.remove(0))
}

/// [`smooth_all`] of several blocks (each frames × n, each smoothed on its own) in one call:
/// the spline's searches then share their lanes, and blocks of one length the gain tables of
/// that length (each channel's result is the one [`smooth_all`] gives for its block alone).
pub(crate) fn smooth_blocks(
    blocks: &[&[f64]],
    n: usize,
    dt: f64,
    rate: f64,
    smoother: &Smoother,
    names: &[String],
) -> Result<Vec<(Kinematics, Vec<ChannelSmoothing>)>, PipelineError> {
    let mut outs = Vec::with_capacity(blocks.len());
    match smoother {
        Smoother::Spline(s) => outs = spline_blocks(blocks, n, dt, s, names)?,
        Smoother::Butterworth {
            filter: fs,
            derivative,
        } => {
            // channel k of block b is entry b·n + k; rows are w = n (at least 1, to chunk by)
            // wide
            let w = n.max(1);
            let channels: Vec<Vec<f64>> = blocks.iter().flat_map(|q| columns(q, n)).collect();
            // each block filtered on its own (a channel error names the block's channel)
            let mut filtered = Vec::with_capacity(channels.len());
            for block in channels.chunks(w) {
                filtered.extend(filter::filter_channels_parallel(block, rate, fs).map_err(
                    |e| PipelineError::Filter {
                        what: "coordinates".into(),
                        source: e,
                    },
                )?);
            }
            for (b, fo) in filtered.chunks(w).enumerate() {
                let frames = blocks[b].len() / w;
                let signals: Vec<&[f64]> = fo.iter().map(|o| &o.signal[..]).collect();
                let (qd, qdd) = derivatives(&signals, frames, dt, *derivative, names)?;
                let kin = Kinematics {
                    q: interleave(&signals, frames),
                    qd,
                    qdd,
                };
                let info = fo
                    .iter()
                    .enumerate()
                    .map(|(k, o)| ChannelSmoothing {
                        coordinate: names[k].clone(),
                        value: o.cutoff_hz.unwrap_or(f64::NAN),
                        noise_sd: None,
                    })
                    .collect();
                outs.push((kin, info));
            }
        }
    }
    Ok(outs)
}

/// The n columns of `a` (frames × n, row-major), read row by row.
pub(crate) fn columns(a: &[f64], n: usize) -> Vec<Vec<f64>> {
    let frames = a.len() / n.max(1);
    let mut cols: Vec<Vec<f64>> = (0..n).map(|_| Vec::with_capacity(frames)).collect();
    for row in a.chunks_exact(n.max(1)) {
        for (c, v) in cols.iter_mut().zip(row) {
            c.push(*v);
        }
    }
    cols
}

/// Columns (each `frames` long) interleaved into a frames × columns.len() array, the rows in
/// parallel (entries past a column's end stay NaN).
pub(crate) fn interleave(cols: &[&[f64]], frames: usize) -> Vec<f64> {
    let n = cols.len();
    let mut out = vec![0.0; frames * n];
    if n == 0 {
        return out;
    }
    const ROWS: usize = 256;
    out.par_chunks_mut(ROWS * n)
        .enumerate()
        .for_each(|(t, chunk)| {
            for (r, row) in chunk.chunks_exact_mut(n).enumerate() {
                let f = t * ROWS + r;
                for (x, c) in row.iter_mut().zip(cols) {
                    *x = c.get(f).copied().unwrap_or(f64::NAN);
                }
            }
        });
    out
}

/// First and second derivatives of the channels (channel k named `names[k]`, each `frames`
/// long), by [`deriv_nan`], interleaved into frames × channels arrays.
pub(crate) fn derivatives(
    channels: &[&[f64]],
    frames: usize,
    dt: f64,
    method: filter::Method,
    names: &[String],
) -> Result<(Vec<f64>, Vec<f64>), PipelineError> {
    assert_eq!(channels.len(), names.len(), "one name per channel");
    let (mut d1, mut d2) = (
        Vec::with_capacity(channels.len()),
        Vec::with_capacity(channels.len()),
    );
    for (x, name) in channels.iter().zip(names) {
        d1.push(deriv_nan(x, dt, 1, method, name)?);
        d2.push(deriv_nan(x, dt, 2, method, name)?);
    }
    Ok((
        interleave(&slices(&d1), frames),
        interleave(&slices(&d2), frames),
    ))
}

/// Each vector as a slice.
pub(crate) fn slices(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(|x| &x[..]).collect()
}

/// Derivative of a signal that may hold NaN runs: each finite segment separately.
pub(crate) fn deriv_nan(
    x: &[f64],
    dt: f64,
    order: usize,
    method: filter::Method,
    name: &str,
) -> Result<Vec<f64>, PipelineError> {
    let mut out = vec![f64::NAN; x.len()];
    let mut k = 0;
    while k < x.len() {
        if !x[k].is_finite() {
            k += 1;
            continue;
        }
        let start = k;
        while k < x.len() && x[k].is_finite() {
            k += 1;
        }
        let seg = &x[start..k];
        match filter::derivative(seg, dt, order, method) {
            Ok(d) => out[start..k].copy_from_slice(&d),
            Err(filter::FilterError::TooShortForStencil { .. }) => {} // stays NaN
            Err(e) => {
                return Err(PipelineError::Filter {
                    what: format!("derivative of {name}"),
                    source: e,
                })
            }
        }
    }
    Ok(out)
}

/// The spline branch of [`smooth_blocks`]: each block smoothed over its **finite span** (from
/// its first to its last frame with a finite value), the frames before and after left NaN —
/// a trial whose markers appear late or leave early (a subject walking into and out of the
/// volume) has no data there to smooth, and a Kalman pass through a long run of missing
/// samples before the first datum only inflates the diffuse prior until it fails.
fn spline_blocks(
    blocks: &[&[f64]],
    n: usize,
    dt: f64,
    s: &filter::SplineSettings,
    names: &[String],
) -> Result<Vec<(Kinematics, Vec<ChannelSmoothing>)>, PipelineError> {
    let spans: Vec<(usize, usize)> = blocks.iter().map(|q| finite_span(q, n)).collect();
    // blocks whose channels all have the block's span go through the table path together,
    // the others (a body measured in fewer frames than the rest) channel by channel
    let ragged: Vec<bool> = blocks
        .iter()
        .zip(&spans)
        .map(|(q, &sp)| (0..n).any(|c| column_span(q, n, c) != sp))
        .collect();
    let whole: Vec<usize> = (0..blocks.len()).filter(|&b| !ragged[b]).collect();
    let trimmed: Vec<&[f64]> = whole
        .iter()
        .map(|&b| &blocks[b][spans[b].0 * n..spans[b].1 * n])
        .collect();
    let mut outs: Vec<Option<(Kinematics, Vec<ChannelSmoothing>)>> = vec![None; blocks.len()];
    // the likelihood searches of `filter::smooth_lanes::LANES` channels at a time in SIMD
    // lanes, the groups in parallel, the results written into the tables
    for (i, (table, fits)) in filter::smooth_table_columns(&trimmed, n, dt, s)
        .into_iter()
        .enumerate()
    {
        let b = whole[i];
        let frames = blocks[b].len() / n.max(1);
        let info = fits
            .iter()
            .enumerate()
            .map(|(k, f)| match f {
                Some(f) => Ok(fit(&names[k], f.log_lambda, f.noise_sd)),
                None => Err(too_short(&names[k], frames, spans[b])),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let pad = |v: Vec<f64>| padded(v, spans[b], frames, n);
        let kin = Kinematics {
            q: pad(table.value),
            qd: pad(table.rate),
            qdd: pad(table.accel),
        };
        outs[b] = Some((kin, info));
    }
    for b in (0..blocks.len()).filter(|&b| ragged[b]) {
        outs[b] = Some(spline_by_channel(blocks[b], n, dt, s, names)?);
    }
    Ok(outs.into_iter().flatten().collect())
}

/// One block (frames × n) smoothed channel by channel, each over its own finite span (the
/// same results as the table path gives a channel of that span).
fn spline_by_channel(
    q: &[f64],
    n: usize,
    dt: f64,
    s: &filter::SplineSettings,
    names: &[String],
) -> Result<(Kinematics, Vec<ChannelSmoothing>), PipelineError> {
    let frames = q.len() / n.max(1);
    let cols = columns(q, n);
    let spans: Vec<(usize, usize)> = (0..n).map(|c| column_span(q, n, c)).collect();
    let refs: Vec<&[f64]> = cols
        .iter()
        .zip(&spans)
        .map(|(c, &(a, b))| &c[a..b])
        .collect();
    let (mut info, mut v, mut r, mut acc) = (vec![], vec![], vec![], vec![]);
    for (k, (sm, &span)) in filter::smooth_splines(&refs, dt, s)
        .into_iter()
        .zip(&spans)
        .enumerate()
    {
        let sm = sm.ok_or_else(|| too_short(&names[k], frames, span))?;
        info.push(fit(&names[k], sm.log_lambda, sm.noise_sd));
        v.push(padded(sm.value, span, frames, 1));
        r.push(padded(sm.rate, span, frames, 1));
        acc.push(padded(sm.accel, span, frames, 1));
    }
    let kin = Kinematics {
        q: interleave(&slices(&v), frames),
        qd: interleave(&slices(&r), frames),
        qdd: interleave(&slices(&acc), frames),
    };
    Ok((kin, info))
}

/// A channel's smoothing as report.json records it.
fn fit(name: &str, log_lambda: f64, noise_sd: f64) -> ChannelSmoothing {
    ChannelSmoothing {
        coordinate: name.to_string(),
        value: log_lambda,
        noise_sd: Some(noise_sd),
    }
}

/// The error of a channel the spline could not smooth over its span (a, b).
pub(crate) fn too_short(name: &str, frames: usize, (a, b): (usize, usize)) -> PipelineError {
    PipelineError::TooShort {
        frames,
        needed: 5,
        why: format!(
            "the spline could not smooth coordinate {name} (fewer than 5 finite samples in \
             frames {a}–{}, or its filter pass failed)",
            b.saturating_sub(1)
        ),
    }
}

/// The frames [a, b) from the first to the last one with a finite value of a frames × n
/// block (the whole block if it has none: its channels are then reported as too short).
pub(crate) fn finite_span(q: &[f64], n: usize) -> (usize, usize) {
    let frames = q.len() / n.max(1);
    span_where(frames, |f| {
        q[f * n..(f + 1) * n].iter().any(|v| v.is_finite())
    })
}

/// The finite span of column `c` of a frames × n block, read in place.
pub(crate) fn column_span(q: &[f64], n: usize, c: usize) -> (usize, usize) {
    span_where(q.len() / n.max(1), |f| q[f * n + c].is_finite())
}

/// The frames [a, b) from the first to the last frame where `has` holds (all `frames` when
/// none does).
fn span_where(frames: usize, has: impl Fn(usize) -> bool) -> (usize, usize) {
    match (
        (0..frames).find(|&f| has(f)),
        (0..frames).rev().find(|&f| has(f)),
    ) {
        (Some(a), Some(b)) => (a, b + 1),
        _ => (0, frames),
    }
}

/// A frames × n table of the span (a, b) placed in a block of `frames` rows, NaN outside.
fn padded(v: Vec<f64>, (a, b): (usize, usize), frames: usize, n: usize) -> Vec<f64> {
    if a == 0 && b == frames {
        return v;
    }
    let mut out = vec![f64::NAN; frames * n];
    out[a * n..b * n].copy_from_slice(&v);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Finite differences are exact for a quadratic (three-point central, second-order
        /// one-sided ends): on every finite run of a signal with gaps, the first derivative is
        /// b + 2ct and the second 2c (closed forms); runs too short for the stencil and the
        /// gaps stay NaN.
        #[test]
        fn derivatives_of_a_quadratic_with_gaps_are_its_closed_forms(
            a in -1.0f64..1.0,
            b in -2.0f64..2.0,
            c in -3.0f64..3.0,
            mask in proptest::collection::vec(proptest::bool::weighted(0.85), 5..80),
        ) {
            let dt = 0.01;
            let t = |k: usize| k as f64 * dt;
            let x: Vec<f64> = mask
                .iter()
                .enumerate()
                .map(|(k, &on)| if on { a + b * t(k) + c * t(k) * t(k) } else { f64::NAN })
                .collect();
            let d1 = deriv_nan(&x, dt, 1, filter::Method::Central, "x").expect("d1");
            let d2 = deriv_nan(&x, dt, 2, filter::Method::Central, "x").expect("d2");
            // the run containing each sample
            let mut k = 0;
            while k < x.len() {
                let start = k;
                while k < x.len() && x[k].is_finite() == x[start].is_finite() {
                    k += 1;
                }
                let len = k - start;
                for i in start..k {
                    if !x[i].is_finite() || len < 3 {
                        prop_assert!(d1[i].is_nan(), "d1[{i}] = {}", d1[i]);
                    } else {
                        prop_assert!((d1[i] - (b + 2.0 * c * t(i))).abs() < 1e-9, "d1[{i}]");
                    }
                    if !x[i].is_finite() || len < 4 {
                        prop_assert!(d2[i].is_nan(), "d2[{i}] = {}", d2[i]);
                    } else {
                        prop_assert!((d2[i] - 2.0 * c).abs() < 1e-6, "d2[{i}] = {}", d2[i]);
                    }
                }
            }
        }

        /// `interleave` undoes `columns` (frames × n, row-major, read back bit for bit).
        #[test]
        fn interleave_undoes_columns(
            n in 1usize..7,
            frames in 0usize..600,
            seed in 0u64..1000,
        ) {
            let a: Vec<f64> = (0..frames * n)
                .map(|i| ((i as u64 * 2654435761 + seed) % 1000) as f64 / 7.0)
                .collect();
            let cols = columns(&a, n);
            prop_assert_eq!(cols.len(), n);
            prop_assert_eq!(interleave(&slices(&cols), frames), a);
        }
    }
}
