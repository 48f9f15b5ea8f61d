//! User-facing settings and multi-channel filtering.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::butter::{butter_lowpass, winter_corrected_cutoff, Butterworth, MAX_ORDER};
use crate::error::{FilterError, Result};
use crate::filtfilt::{effective_padlen, filtfilt_lanes_into, PadType, LANES};
use crate::gaps::{
    fill_short_gaps, filter_channel_with_gaps, GapPolicy, GapReport, Segment, SplineKind,
};
use crate::residual::{residual_analysis, ResidualOptions};

/// The cutoff: a frequency, or chosen per channel by Winter's residual analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cutoff {
    /// A fixed cutoff in Hz (the −3 dB point of one pass, or of the double pass when
    /// `winter_correction` is on).
    Hz(f64),
    /// Chosen per channel by [`residual_analysis`].
    Auto,
}

impl Default for Cutoff {
    fn default() -> Self {
        Cutoff::Hz(6.0)
    }
}

impl std::str::FromStr for Cutoff {
    type Err = FilterError;
    fn from_str(s: &str) -> Result<Self> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("auto") {
            return Ok(Cutoff::Auto);
        }
        t.parse::<f64>()
            .map(Cutoff::Hz)
            .map_err(|_| FilterError::InvalidSetting {
                field: "cutoff",
                reason: format!("expected a frequency in Hz or `auto`, got `{t}`"),
            })
    }
}

/// Everything that defines how a channel is filtered.
///
/// `order` is the *design* order as in SciPy's `butter`; the forward–backward pass doubles the
/// effective order (see the crate docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FilterSettings {
    /// Cutoff in Hz or `Auto` (default 6 Hz).
    pub cutoff: Cutoff,
    /// Design order, 1–8 (default 4).
    pub order: usize,
    /// Padding (default odd, as SciPy).
    pub padtype: PadType,
    /// Padding length; None gives SciPy's `3 · (order + 1)`.
    pub padlen: Option<usize>,
    /// Design at Winter's corrected cutoff so the *double pass* is −3 dB at `cutoff`
    /// (default off, i.e. SciPy's behaviour).
    pub winter_correction: bool,
    /// Longest gap interpolated before filtering (default 10 frames).
    pub max_gap_frames: usize,
    /// Spline used to fill short gaps (default not-a-knot).
    pub gap_spline: SplineKind,
}

impl Default for FilterSettings {
    fn default() -> Self {
        FilterSettings {
            cutoff: Cutoff::default(),
            order: 4,
            padtype: PadType::Odd,
            padlen: None,
            winter_correction: false,
            max_gap_frames: 10,
            gap_spline: SplineKind::NotAKnot,
        }
    }
}

impl FilterSettings {
    /// Check what can be checked without the sampling rate.
    pub fn validate(&self) -> Result<()> {
        if self.order == 0 || self.order > MAX_ORDER {
            return Err(FilterError::InvalidOrder(self.order));
        }
        if let Cutoff::Hz(f) = self.cutoff {
            if !(f.is_finite() && f > 0.0) {
                return Err(FilterError::InvalidSetting {
                    field: "cutoff",
                    reason: format!("must be a finite positive frequency in Hz, got {f}"),
                });
            }
        }
        Ok(())
    }

    /// The gap policy part of the settings.
    pub fn gap_policy(&self) -> GapPolicy {
        GapPolicy {
            max_gap_frames: self.max_gap_frames,
            spline: self.gap_spline,
        }
    }

    /// Residual-analysis options matching these settings (same order, padding, correction).
    pub fn residual_options(&self) -> ResidualOptions {
        ResidualOptions {
            order: self.order,
            padtype: self.padtype,
            padlen: self.padlen,
            winter_correction: self.winter_correction,
            ..ResidualOptions::default()
        }
    }

    /// Design the filter for a numeric cutoff at `rate_hz`, applying Winter's correction if
    /// enabled. Errors with [`FilterError::AutoCutoffUnresolved`] if the cutoff is `Auto`.
    pub fn design(&self, rate_hz: f64) -> Result<Butterworth> {
        self.validate()?;
        match self.cutoff {
            Cutoff::Hz(f) => self.design_at(f, rate_hz),
            Cutoff::Auto => Err(FilterError::AutoCutoffUnresolved),
        }
    }

    fn design_at(&self, cutoff_hz: f64, rate_hz: f64) -> Result<Butterworth> {
        let fd = if self.winter_correction {
            winter_corrected_cutoff(cutoff_hz, rate_hz, self.order, 2)?
        } else {
            cutoff_hz
        };
        butter_lowpass(self.order, fd, rate_hz)
    }
}

/// One channel filtered by [`filter_channels_parallel`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelOutput {
    /// The filtered signal (NaN where data stays missing).
    pub signal: Vec<f64>,
    /// The requested cutoff used for this channel (the residual analysis's choice for `Auto`),
    /// Hz; None if the channel had no data to analyse.
    pub cutoff_hz: Option<f64>,
    /// The design cutoff actually given to `butter` (differs when Winter's correction is on).
    pub design_cutoff_hz: Option<f64>,
    /// What happened to the gaps.
    pub gaps: GapReport,
}

/// Filter many channels sampled at `rate_hz` independently and in parallel (rayon), with the
/// gap policy of `settings`. With `Cutoff::Auto` each channel gets its own cutoff from a
/// residual analysis of its longest segment (after short gaps are filled).
///
/// Errors name the channel ([`FilterError::Channel`]).
pub fn filter_channels_parallel<C>(
    channels: &[C],
    rate_hz: f64,
    settings: &FilterSettings,
) -> Result<Vec<ChannelOutput>>
where
    C: AsRef<[f64]> + Sync,
{
    settings.validate()?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(FilterError::InvalidRate(rate_hz));
    }
    // Design once for a fixed cutoff (also validates it against the rate before any work).
    let fixed = match settings.cutoff {
        Cutoff::Hz(f) => Some((f, settings.design_at(f, rate_hz)?)),
        Cutoff::Auto => None,
    };
    let tag = |index: usize| {
        move |e: FilterError| FilterError::Channel {
            index,
            source: Box::new(e),
        }
    };
    let Some((cutoff, filter)) = fixed.as_ref() else {
        return channels
            .par_iter()
            .enumerate()
            .map(|(index, ch)| filter_one(ch.as_ref(), rate_hz, settings, None).map_err(tag(index)))
            .collect();
    };
    // Fixed cutoff: groups of LANES complete channels of equal length run interleaved
    // (identical results, better use of the processor); anything else channel by channel.
    let edge = effective_padlen(filter, settings.padtype, settings.padlen);
    let chunks: Vec<Vec<ChannelOutput>> = channels
        .par_chunks(LANES)
        .enumerate()
        .map(|(chunk, group)| {
            let base = chunk * LANES;
            let n = group[0].as_ref().len();
            let lanes_ok = group.len() == LANES
                && group.iter().all(|c| {
                    let c = c.as_ref();
                    c.len() == n && c.len() > edge && c.iter().all(|v| v.is_finite())
                });
            if lanes_ok {
                let refs: [&[f64]; LANES] = std::array::from_fn(|l| group[l].as_ref());
                let mut outs: [Vec<f64>; LANES] =
                    std::array::from_fn(|_| Vec::with_capacity(n + 2 * edge));
                filtfilt_lanes_into(filter, refs, settings.padtype, settings.padlen, &mut outs)
                    .map_err(tag(base))?;
                Ok(outs
                    .into_iter()
                    .map(|signal| ChannelOutput {
                        signal,
                        cutoff_hz: Some(*cutoff),
                        design_cutoff_hz: Some(filter.cutoff_hz()),
                        gaps: GapReport {
                            segments: vec![Segment {
                                start: 0,
                                len: n,
                                filtered: true,
                            }],
                            ..GapReport::default()
                        },
                    })
                    .collect())
            } else {
                group
                    .iter()
                    .enumerate()
                    .map(|(j, ch)| {
                        filter_one(ch.as_ref(), rate_hz, settings, fixed.as_ref())
                            .map_err(tag(base + j))
                    })
                    .collect()
            }
        })
        .collect::<Result<_>>()?;
    Ok(chunks.into_iter().flatten().collect())
}

fn filter_one(
    x: &[f64],
    rate_hz: f64,
    settings: &FilterSettings,
    fixed: Option<&(f64, Butterworth)>,
) -> Result<ChannelOutput> {
    let policy = settings.gap_policy();
    let owned;
    let (cutoff, filter) = match fixed {
        Some((f, b)) => (*f, b),
        None => {
            let mut filled = x.to_vec();
            let report = fill_short_gaps(&mut filled, &policy);
            let Some(seg) = report.segments.iter().max_by_key(|s| s.len) else {
                return Ok(ChannelOutput {
                    signal: vec![f64::NAN; x.len()],
                    cutoff_hz: None,
                    design_cutoff_hz: None,
                    gaps: report,
                });
            };
            let data = &filled[seg.start..seg.start + seg.len];
            let r = residual_analysis(data, rate_hz, &settings.residual_options())?;
            owned = settings.design_at(r.cutoff_hz, rate_hz)?;
            (r.cutoff_hz, &owned)
        }
    };
    let g = filter_channel_with_gaps(filter, x, settings.padtype, settings.padlen, &policy)?;
    Ok(ChannelOutput {
        signal: g.signal,
        cutoff_hz: Some(cutoff),
        design_cutoff_hz: Some(filter.cutoff_hz()),
        gaps: g.report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filtfilt::filtfilt;

    #[test]
    fn defaults_are_the_documented_ones() {
        let s = FilterSettings::default();
        assert_eq!(s.order, 4);
        assert_eq!(s.padtype, PadType::Odd);
        assert_eq!(s.padlen, None);
        assert_eq!(s.max_gap_frames, 10);
        assert!(!s.winter_correction);
        assert!(s.validate().is_ok());
    }

    #[test]
    fn validate_rejects_bad_order_and_cutoff() {
        let s = FilterSettings {
            order: 9,
            ..Default::default()
        };
        assert!(s.validate().is_err());
        let s = FilterSettings {
            cutoff: Cutoff::Hz(-2.0),
            ..Default::default()
        };
        assert!(s.validate().is_err());
        let s = FilterSettings {
            cutoff: Cutoff::Hz(60.0),
            ..Default::default()
        };
        assert!(matches!(
            s.design(100.0),
            Err(FilterError::InvalidCutoff { .. })
        ));
        let s = FilterSettings {
            cutoff: Cutoff::Auto,
            ..Default::default()
        };
        assert_eq!(s.design(100.0), Err(FilterError::AutoCutoffUnresolved));
    }

    #[test]
    fn serde_round_trip_with_defaults_for_missing_fields() {
        let s: FilterSettings =
            serde_json::from_str(r#"{"cutoff": {"hz": 8.0}, "padtype": "even"}"#).expect("ok");
        assert_eq!(s.cutoff, Cutoff::Hz(8.0));
        assert_eq!(s.padtype, PadType::Even);
        assert_eq!(s.order, 4);
        let back: FilterSettings =
            serde_json::from_str(&serde_json::to_string(&s).expect("ser")).expect("de");
        assert_eq!(back, s);
        let a: FilterSettings = serde_json::from_str(r#"{"cutoff": "auto"}"#).expect("ok");
        assert_eq!(a.cutoff, Cutoff::Auto);
    }

    #[test]
    fn parses_cli_values() {
        assert_eq!("auto".parse::<Cutoff>(), Ok(Cutoff::Auto));
        assert_eq!("6.5".parse::<Cutoff>(), Ok(Cutoff::Hz(6.5)));
        assert!("six".parse::<Cutoff>().is_err());
        assert_eq!("EVEN".parse::<PadType>(), Ok(PadType::Even));
        assert!("zero".parse::<PadType>().is_err());
    }

    #[test]
    fn parallel_channels_equal_sequential_filtfilt() {
        // 11 channels: two interleaved groups of four plus three single ones.
        let mut chans: Vec<Vec<f64>> = (0..11)
            .map(|c| {
                (0..500)
                    .map(|i| ((i * (c + 1)) as f64 * 0.013).sin() + 0.1 * c as f64)
                    .collect()
            })
            .collect();
        chans[5][40] = f64::NAN; // the second group falls back to channel by channel
        let s = FilterSettings::default();
        let out = filter_channels_parallel(&chans, 100.0, &s).expect("ok");
        assert_eq!(out.len(), 11);
        assert_eq!(out[5].gaps.interpolated_frames, 1);
        assert!(out[5].signal.iter().all(|v| v.is_finite()));
        let f = s.design(100.0).expect("ok");
        for (i, (o, c)) in out.iter().zip(chans.iter()).enumerate() {
            assert_eq!(o.cutoff_hz, Some(6.0));
            if i != 5 {
                assert_eq!(o.signal, filtfilt(&f, c, PadType::Odd, None).expect("ok"));
            }
        }
    }

    #[test]
    fn channel_errors_name_the_channel() {
        let chans = vec![vec![0.0; 100], vec![0.0; 5]];
        let e = filter_channels_parallel(&chans, 100.0, &FilterSettings::default())
            .expect_err("second too short");
        assert!(matches!(e, FilterError::Channel { index: 1, .. }));
        assert!(e.to_string().starts_with("channel 1:"));
    }
}
