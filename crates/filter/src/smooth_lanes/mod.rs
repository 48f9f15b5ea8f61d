//! The smoothing spline of many signals at once: the maximum-likelihood searches of up to
//! [`LANES`] signals of the same length run in lockstep, their Kalman filter passes
//! ([`crate::smooth`]) one lane per signal, so the covariance recursion — most of a pass's
//! arithmetic until the steady state — runs on SIMD vectors across signals.
//!
//! Every lane performs exactly the operations of the one-signal filter, in the same order
//! (element-wise across lanes, no fused multiply-add), and its search takes the same grid
//! points and Brent steps (its Brent search driven point by point): [`smooth_splines`] returns
//! what [`smooth_spline`](crate::smooth_spline) returns for each signal, bit for bit. Lanes
//! whose pass was pruned or whose search has converged are masked out; the covariance work
//! of a step is skipped once every remaining lane is in the steady state. For signals
//! without a missing sample the covariance half of a pass depends on λ and the length only:
//! it is computed once per λ (`GainTable`, 8 values of λ at a time) and shared, and the
//! final smoothing pass of every λ comes from one `SmootherPlan`, applied to up to 8
//! signals of one length at a time in lanes (each lane its own plan).

//!
//! # Where the parts live
//!
//! - `vector`: the one-signal filter's matrix operations on a matrix per lane;
//! - `kalman`: the likelihood passes in lanes (`kalman::kalman_lanes`), and the same
//!   from gain tables (`kalman::kalman_tabled`);
//! - `tables`: the gain tables, built 8 values of λ at a time;
//! - `plans`: the smoother plans of the final pass, applied in lanes;
//! - `search`: the grid and Brent's method of up to 8 signals in lockstep;
//! - `batch`: the stages of a batch, from the signals to the results;
//! - `shared`: the joint likelihood of a shared-λ search, the signals in lanes;
//! - `sink`: where the signals come from and the results go.

/// Defines `$name`, which runs `$generic` in an AVX2 build where the CPU has it (chosen at
/// run time, `$avx`) and otherwise in the baseline build (SSE2 on x86-64). The two builds
/// give bit-identical results: every operation is element-wise across lanes and nothing is
/// fused (Rust never contracts `a * b + c`), so only the vector width differs.
macro_rules! avx2_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident / $avx:ident => $generic:ident ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty
    ) => {
        $(#[$meta])*
        $vis fn $name<const D: usize>($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            if $crate::smooth_lanes::avx2_available() {
                #[allow(unsafe_code)]
                // SAFETY: the AVX2 build only requires the CPU feature AVX2, which
                // `avx2_available` has just detected at run time. Its body is safe Rust.
                unsafe {
                    return $avx::<D>($($arg),*);
                }
            }
            $generic::<D>($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx<const D: usize>($($arg: $ty),*) -> $ret {
            $generic::<D>($($arg),*)
        }
    };
}

/// Whether the AVX2 build of the lane filter can run here (checked once, cached by std).
/// Both builds give bit-identical results: every operation is element-wise across lanes
/// and no multiply-add is fused, so only the vector width differs.
#[cfg(target_arch = "x86_64")]
fn avx2_available() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

mod batch;
mod kalman;
mod plans;
mod search;
pub(crate) mod shared;
mod sink;
mod tables;
mod vector;

use batch::{fits_d, smooth_splines_d};
pub use sink::{ChannelFit, SmoothedTable};
use sink::{Results, Signals, Sink, TableColumns, Tables};

use crate::smooth::{shared_log_lambda, Smoothed, SplineSettings};
use std::sync::{Mutex, OnceLock};

/// Signals per lane group.
pub const LANES: usize = 8;

/// Smooths every signal of `signals` (step `dt`, s) as [`smooth_spline`](crate::smooth_spline)
/// does, with identical results, the likelihood searches of up to [`LANES`] signals of
/// the same length run together in SIMD lanes and the groups in parallel (rayon).
/// `result[i]` is `None` where `smooth_spline` gives `None`. With
/// [`SplineSettings::shared_lambda`] the signals share one λ ([`shared_log_lambda`]).
pub fn smooth_splines(
    signals: &[&[f64]],
    dt: f64,
    settings: &SplineSettings,
) -> Vec<Option<Smoothed>> {
    let shared = with_shared_lambda(signals, dt, settings);
    let settings = shared.as_ref().unwrap_or(settings);
    let out = Results((0..signals.len()).map(|_| OnceLock::new()).collect());
    smooth_by_order(signals, dt, settings, &out);
    out.0
        .into_iter()
        .map(|r| r.into_inner().flatten())
        .collect()
}

/// The fit — log₁₀ λ (λ in s^(1−2m), after [`SplineSettings::smoothing_factor`]) and the
/// noise level — that [`smooth_splines`] gives every signal (its `log_lambda` and
/// `noise_sd`, bit for bit), by the same search, without the final smoothing passes and
/// their memory per sample: `None` where it gives `None`, log₁₀ λ = +∞ for a constant
/// signal. A signal smoothed later with `log_lambda: Some(that)` and `smoothing_factor: 1`
/// gets the result [`smooth_splines`] gives it.
pub fn spline_fits(
    signals: &[&[f64]],
    dt: f64,
    settings: &SplineSettings,
) -> Vec<Option<ChannelFit>> {
    let shared = with_shared_lambda(signals, dt, settings);
    let settings = shared.as_ref().unwrap_or(settings);
    match settings.order {
        3 => fits_d::<3>(signals, dt, settings),
        4 => fits_d::<4>(signals, dt, settings),
        5 => fits_d::<5>(signals, dt, settings),
        6 => fits_d::<6>(signals, dt, settings),
        7 => fits_d::<7>(signals, dt, settings),
        _ => vec![None; signals.len()],
    }
}

/// [`smooth_splines`] of the columns of frame-major tables (`width` columns each; table b
/// has `tables[b].len() / width` rows), the results written straight into frame-major
/// tables of the same shape — no per-channel vectors of the results, no copy to interleave
/// them. Column c of table b gets what `smooth_splines` gives for that column, bit for bit
/// (NaN where it gives `None`); `fits[c]` of table b its λ and noise level (`None` there).
/// With [`SplineSettings::shared_lambda`] the columns of each table share one λ.
///
/// # Panics
/// If a table's length is not a multiple of `width` (`width` 0 with a non-empty table).
pub fn smooth_table_columns(
    tables: &[&[f64]],
    width: usize,
    dt: f64,
    settings: &SplineSettings,
) -> Vec<(SmoothedTable, Vec<Option<ChannelFit>>)> {
    assert!(
        tables.iter().all(|t| if width == 0 {
            t.is_empty()
        } else {
            t.len() % width == 0
        }),
        "every table holds whole rows of {width} columns"
    );
    if settings.shared_lambda && settings.log_lambda.is_none() {
        // each table its own shared λ, then the tables as with a given λ
        return tables
            .iter()
            .flat_map(|t| {
                let cols = columns(t, width);
                let refs: Vec<&[f64]> = cols.iter().map(|c| &c[..]).collect();
                // no column to share (all settled without a search): as one by one
                let fixed = with_shared_lambda(&refs, dt, settings).unwrap_or(SplineSettings {
                    shared_lambda: false,
                    ..settings.clone()
                });
                smooth_table_columns(&[t], width, dt, &fixed)
            })
            .collect();
    }
    let out = Tables {
        width,
        tables: tables
            .iter()
            .map(|t| {
                Mutex::new(SmoothedTable {
                    value: vec![f64::NAN; t.len()],
                    rate: vec![f64::NAN; t.len()],
                    accel: vec![f64::NAN; t.len()],
                })
            })
            .collect(),
        fits: (0..tables.len() * width).map(|_| OnceLock::new()).collect(),
    };
    smooth_by_order(&TableColumns { tables, width }, dt, settings, &out);
    let mut fits = out.fits.into_iter().map(|f| f.into_inner().flatten());
    out.tables
        .into_iter()
        .map(|t| {
            let t = t
                .into_inner()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            (t, fits.by_ref().take(width).collect())
        })
        .collect()
}

/// `settings` with the λ the signals share fixed, when it is to be shared and searched
/// (`None`: `settings` as they are; also when no signal takes part, all then being settled
/// without a search).
fn with_shared_lambda(
    signals: &[&[f64]],
    dt: f64,
    settings: &SplineSettings,
) -> Option<SplineSettings> {
    if !settings.shared_lambda || settings.log_lambda.is_some() {
        return None;
    }
    shared_log_lambda(signals, dt, settings).map(|v| SplineSettings {
        log_lambda: Some(v),
        ..settings.clone()
    })
}

/// The `width` columns of a frame-major table.
fn columns(t: &[f64], width: usize) -> Vec<Vec<f64>> {
    (0..width)
        .map(|c| t.iter().skip(c).step_by(width).copied().collect())
        .collect()
}

/// [`smooth_splines_d`] of the order of `settings` (`None` for every signal where the
/// order is not supported, as [`smooth_spline`](crate::smooth_spline) gives).
fn smooth_by_order(
    signals: &(impl Signals + ?Sized),
    dt: f64,
    settings: &SplineSettings,
    sink: &impl Sink,
) {
    match settings.order {
        3 => smooth_splines_d::<3>(signals, dt, settings, sink),
        4 => smooth_splines_d::<4>(signals, dt, settings, sink),
        5 => smooth_splines_d::<5>(signals, dt, settings, sink),
        6 => smooth_splines_d::<6>(signals, dt, settings, sink),
        7 => smooth_splines_d::<7>(signals, dt, settings, sink),
        // an order the filter is not built for: `None` for every signal, as smooth_spline
        _ => (0..signals.count()).for_each(|i| sink.put(i, None)),
    }
}

#[cfg(test)]
mod tests;
