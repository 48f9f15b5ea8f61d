//! Gait events — foot strike and foot off — from the vertical ground reaction of a plate
//! (this file) or from the heel and toe markers ([`markers`], Zeni et al. 2008).
//!
//! ## From the force (threshold crossings)
//! With the vertical force F(t) of one foot (N, positive when the foot pushes on the
//! ground, i.e. the upward ground reaction) and the threshold F₀ (default 20 N):
//!
//! * the foot is in contact where F ≥ F₀; a **foot strike** is an upward crossing of F₀ and
//!   a **foot off** a downward one;
//! * the time of a crossing between samples i−1 and i is interpolated linearly,
//!   t = t_{i−1} + (F₀ − F_{i−1}) / (F_i − F_{i−1}) · (t_i − t_{i−1});
//! * noise: an interior interval below F₀ shorter than `min_swing_s` (default 0.05 s) is a
//!   dip inside one contact and is bridged first; then an interior contact shorter than
//!   `min_contact_s` (default 0.05 s) is a spike and is dropped. Walking stance lasts
//!   0.5–0.8 s and swing 0.35–0.5 s, a sprint's contact ≈ 0.1 s: both defaults sit well
//!   below the shortest real phase and above a plate's ringing (a few ms);
//! * a non-finite force sample is a gap: the series is cut there and no event is reported
//!   at a cut or at the ends of the series (the contact state before the first sample is
//!   unknown), so a series that starts in stance gives no strike at its first sample.
//!
//! Any sampling rate works: only the time column is used. Several series may belong to one
//! foot (one per plate it steps on); the caller names the side of each.

pub mod markers;

use crate::GaitError;
use serde::{Deserialize, Serialize};

/// The default vertical-force threshold, N.
pub const FORCE_THRESHOLD_N: f64 = 20.0;
/// The default shortest contact, s.
pub const MIN_CONTACT_S: f64 = 0.05;
/// The default shortest interval without contact, s.
pub const MIN_SWING_S: f64 = 0.05;

/// Which foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The left foot.
    Left,
    /// The right foot.
    Right,
}

impl Side {
    /// Both sides, left first.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// The side an OpenSim-style name ends with: `…_r` right, `…_l` left, else `None`
    /// (`calcn_r`, `hip_l`; the one rule for joints, bodies and force series).
    pub fn of_name(name: &str) -> Option<Side> {
        if name.ends_with("_r") {
            Some(Side::Right)
        } else if name.ends_with("_l") {
            Some(Side::Left)
        } else {
            None
        }
    }

    /// `left` or `right` (as serialised).
    pub fn as_str(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// Which event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// Initial contact of the foot with the ground (heel strike in normal walking).
    FootStrike,
    /// The foot leaves the ground (toe off).
    FootOff,
}

/// What an event was found from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventSource {
    /// A crossing of the vertical-force threshold.
    Force,
    /// An extremum of the heel or toe marker relative to the pelvis (Zeni et al. 2008).
    Markers,
}

/// One gait event (serialised as in `report.json`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaitEvent {
    /// The foot.
    pub side: Side,
    /// Strike or off.
    pub kind: EventKind,
    /// Time, s (on the time axis of the series it came from).
    pub time_s: f64,
    /// Force or markers.
    pub source: EventSource,
}

/// Settings of the events from the force. Every field has its default in one place
/// ([`Default`]); a settings file may give any subset of them (`serde(default)`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ForceEventSettings {
    /// Vertical force at and above which the foot is in contact, N (default 20; > 0).
    pub threshold_n: f64,
    /// Interior contacts shorter than this are noise and dropped, s (default 0.05; ≥ 0).
    pub min_contact_s: f64,
    /// Interior intervals without contact shorter than this are bridged, s (default 0.05;
    /// ≥ 0).
    pub min_swing_s: f64,
}

impl Default for ForceEventSettings {
    fn default() -> Self {
        ForceEventSettings {
            threshold_n: FORCE_THRESHOLD_N,
            min_contact_s: MIN_CONTACT_S,
            min_swing_s: MIN_SWING_S,
        }
    }
}

impl ForceEventSettings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), GaitError> {
        if !(self.threshold_n > 0.0 && self.threshold_n.is_finite()) {
            return Err(GaitError::Settings(format!(
                "threshold_n must be positive and finite, got {}",
                self.threshold_n
            )));
        }
        for (name, v) in [
            ("min_contact_s", self.min_contact_s),
            ("min_swing_s", self.min_swing_s),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(GaitError::Settings(format!(
                    "{name} must be finite and ≥ 0, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// The vertical force of one foot on one plate (or of one foot over the whole trial).
#[derive(Clone, Copy, Debug)]
pub struct ForceSeries<'a> {
    /// The foot the force belongs to.
    pub side: Side,
    /// A name for error messages (e.g. the column or the plate).
    pub name: &'a str,
    /// Time of each sample, s, finite and strictly increasing.
    pub time: &'a [f64],
    /// Vertical ground reaction, N, positive upward (NaN = gap).
    pub vertical_force: &'a [f64],
}

/// Foot strikes and foot offs of every series, sorted by time (ties: left first).
pub fn force_events(
    series: &[ForceSeries<'_>],
    settings: &ForceEventSettings,
) -> Result<Vec<GaitEvent>, GaitError> {
    settings.validate()?;
    let mut events = Vec::new();
    for s in series {
        for (kind, time_s) in contact_events(s.name, s.time, s.vertical_force, settings)? {
            events.push(GaitEvent {
                side: s.side,
                kind,
                time_s,
                source: EventSource::Force,
            });
        }
    }
    sort_events(&mut events);
    Ok(events)
}

/// Sorts events by time, then side (left first), strikes before offs.
pub(crate) fn sort_events(events: &mut [GaitEvent]) {
    events.sort_by(|a, b| {
        a.time_s
            .total_cmp(&b.time_s)
            .then(a.side.cmp(&b.side))
            .then((a.kind == EventKind::FootOff).cmp(&(b.kind == EventKind::FootOff)))
    });
}

/// Checks that `time` is finite and strictly increasing and `values` as long.
pub(crate) fn check_series(what: &str, time: &[f64], n_values: usize) -> Result<(), GaitError> {
    if n_values != time.len() {
        return Err(GaitError::Length {
            what: what.to_string(),
            expected: time.len(),
            got: n_values,
        });
    }
    for (i, &t) in time.iter().enumerate() {
        let increasing = i == 0 || t > time[i - 1];
        if !(t.is_finite() && increasing) {
            return Err(GaitError::Time {
                what: what.to_string(),
                index: i,
                value: t,
            });
        }
    }
    Ok(())
}

/// The events of one force series, in time order: upward crossings of the threshold are
/// foot strikes, downward ones foot offs (module docs: interpolation, noise, gaps).
pub fn contact_events(
    name: &str,
    time: &[f64],
    force: &[f64],
    settings: &ForceEventSettings,
) -> Result<Vec<(EventKind, f64)>, GaitError> {
    settings.validate()?;
    check_series(name, time, force.len())?;
    let mut events = Vec::new();
    let mut start = 0;
    while start < force.len() {
        if !force[start].is_finite() {
            start += 1;
            continue;
        }
        let end = (start..force.len())
            .find(|&i| !force[i].is_finite())
            .unwrap_or(force.len());
        segment_events(&time[start..end], &force[start..end], settings, &mut events);
        start = end;
    }
    Ok(events)
}

/// Events of one gap-free segment, appended to `out`.
fn segment_events(
    time: &[f64],
    force: &[f64],
    s: &ForceEventSettings,
    out: &mut Vec<(EventKind, f64)>,
) {
    let thr = s.threshold_n;
    let first_on = force[0] >= thr;
    // The state changes between samples i − 1 and i at the crossing time.
    let mut crossings: Vec<f64> = (1..force.len())
        .filter(|&i| (force[i] >= thr) != (force[i - 1] >= thr))
        .map(|i| {
            let (f0, f1) = (force[i - 1], force[i]);
            time[i - 1] + (thr - f0) / (f1 - f0) * (time[i] - time[i - 1])
        })
        .collect();
    drop_short_runs(first_on, &mut crossings, false, s.min_swing_s);
    drop_short_runs(first_on, &mut crossings, true, s.min_contact_s);
    for (k, &t) in crossings.iter().enumerate() {
        // Crossing k ends run k and starts run k + 1, in contact when first_on ^ (k + 1 odd).
        let kind = if first_on ^ (k % 2 == 0) {
            EventKind::FootStrike
        } else {
            EventKind::FootOff
        };
        out.push((kind, t));
    }
}

/// Removes the interior runs in state `on` shorter than `min` s, merging their neighbours.
///
/// Run k lies between crossings k − 1 and k and is in contact when `first_on` xor (k odd);
/// runs 0 and `crossings.len()` touch the segment's ends and are never removed.
fn drop_short_runs(first_on: bool, crossings: &mut Vec<f64>, on: bool, min: f64) {
    let mut k = 1;
    while k < crossings.len() {
        let state = first_on ^ (k % 2 == 1);
        if state == on && crossings[k] - crossings[k - 1] < min {
            // Runs k − 1 and k + 1 merge; the next run in state `on` is now run k again.
            crossings.drain(k - 1..=k);
        } else {
            k += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn times(n: usize, rate: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 / rate).collect()
    }

    #[test]
    fn defaults_validate_and_fill_a_partial_settings_file() {
        let d = ForceEventSettings::default();
        assert!(d.validate().is_ok());
        assert_eq!(
            (d.threshold_n, d.min_contact_s, d.min_swing_s),
            (20.0, 0.05, 0.05)
        );
        let p: ForceEventSettings = serde_json::from_str(r#"{"threshold_n": 10}"#).expect("json");
        assert_eq!(
            p,
            ForceEventSettings {
                threshold_n: 10.0,
                ..d.clone()
            }
        );
        for bad in [
            ForceEventSettings {
                threshold_n: 0.0,
                ..d.clone()
            },
            ForceEventSettings {
                threshold_n: f64::NAN,
                ..d.clone()
            },
            ForceEventSettings {
                min_contact_s: -1.0,
                ..d.clone()
            },
            ForceEventSettings {
                min_swing_s: f64::INFINITY,
                ..d.clone()
            },
        ] {
            assert!(matches!(bad.validate(), Err(GaitError::Settings(_))));
        }
    }

    #[test]
    fn a_ramp_crosses_where_the_line_does() {
        // F = 100 t − 10 N at 10 Hz crosses 20 N at t = 0.3 s exactly; then falls.
        let t = times(11, 10.0);
        let f: Vec<f64> = t
            .iter()
            .map(|&t| 100.0 * (0.5 - (t - 0.5).abs()) - 10.0)
            .collect();
        let e = contact_events("ramp", &t, &f, &ForceEventSettings::default()).expect("events");
        assert_eq!(e.len(), 2);
        assert_eq!(e[0].0, EventKind::FootStrike);
        assert!((e[0].1 - 0.3).abs() < 1e-12, "{e:?}");
        assert_eq!(e[1].0, EventKind::FootOff);
        assert!((e[1].1 - 0.7).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn a_dip_is_bridged_and_a_spike_dropped() {
        // 1 kHz: contact 0.1–0.4 s with a 20 ms dip at 0.2 s; a 10 ms spike at 0.6 s.
        let t = times(1000, 1000.0);
        let f: Vec<f64> = t
            .iter()
            .map(|&t| {
                let contact = (0.1..0.4).contains(&t) && !(0.2..0.22).contains(&t);
                let spike = (0.6..0.61).contains(&t);
                if contact || spike {
                    500.0
                } else {
                    0.0
                }
            })
            .collect();
        let e = contact_events("f", &t, &f, &ForceEventSettings::default()).expect("events");
        let kinds: Vec<EventKind> = e.iter().map(|e| e.0).collect();
        assert_eq!(kinds, [EventKind::FootStrike, EventKind::FootOff], "{e:?}");
        assert!(e[0].1 > 0.099 && e[0].1 < 0.1, "{e:?}");
        assert!(e[1].1 > 0.399 && e[1].1 < 0.4, "{e:?}");
        // Without the noise rejection both show.
        let raw = ForceEventSettings {
            min_contact_s: 0.0,
            min_swing_s: 0.0,
            ..ForceEventSettings::default()
        };
        assert_eq!(contact_events("f", &t, &f, &raw).expect("events").len(), 6);
    }

    #[test]
    fn no_event_at_the_ends_or_at_a_gap() {
        // Starts loaded, a gap inside the second contact: only the crossings inside.
        let t = times(12, 10.0);
        let f = [
            100.0,
            100.0,
            0.0,
            0.0,
            100.0,
            f64::NAN,
            100.0,
            0.0,
            0.0,
            0.0,
            0.0,
            100.0,
        ];
        let s = ForceEventSettings::default();
        let e = contact_events("f", &t, &f, &s).expect("events");
        let want = [
            (EventKind::FootOff, 0.1 + 0.8 * 0.1),
            (EventKind::FootStrike, 0.3 + 0.2 * 0.1),
            (EventKind::FootOff, 0.6 + 0.8 * 0.1),
            (EventKind::FootStrike, 1.0 + 0.2 * 0.1),
        ];
        assert_eq!(e.len(), want.len(), "{e:?}");
        for (g, w) in e.iter().zip(want) {
            assert_eq!(g.0, w.0);
            assert!((g.1 - w.1).abs() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn bad_series_are_named() {
        let s = ForceEventSettings::default();
        let e = contact_events("plate 2", &[0.0, 0.1], &[1.0], &s).expect_err("length");
        assert!(e.to_string().contains("plate 2"), "{e}");
        let e = contact_events("plate 2", &[0.0, 0.0], &[1.0, 2.0], &s).expect_err("time");
        assert!(matches!(e, GaitError::Time { index: 1, .. }), "{e}");
    }

    #[test]
    fn series_are_merged_by_side_and_time() {
        let t = times(10, 10.0);
        let right = [0.0, 50.0, 50.0, 50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let left = [0.0, 0.0, 0.0, 0.0, 0.0, 50.0, 50.0, 50.0, 0.0, 0.0];
        let series = [
            ForceSeries {
                side: Side::Right,
                name: "r",
                time: &t,
                vertical_force: &right,
            },
            ForceSeries {
                side: Side::Left,
                name: "l",
                time: &t,
                vertical_force: &left,
            },
        ];
        let e = force_events(&series, &ForceEventSettings::default()).expect("events");
        let got: Vec<(Side, EventKind)> = e.iter().map(|e| (e.side, e.kind)).collect();
        use EventKind::*;
        assert_eq!(
            got,
            [
                (Side::Right, FootStrike),
                (Side::Right, FootOff),
                (Side::Left, FootStrike),
                (Side::Left, FootOff)
            ]
        );
        assert!(e.iter().all(|e| e.source == EventSource::Force));
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// A force that steps between levels at given samples has its events in the
            /// sample interval of each step, where the chord crosses the threshold.
            #[test]
            fn events_of_a_piecewise_constant_force_are_at_the_steps(
                rate in 50.0f64..2000.0,
                lo in 0.0f64..15.0,
                hi in 30.0f64..1500.0,
                runs in proptest::collection::vec(5usize..60, 2..8),
                start_on in any::<bool>(),
            ) {
                let mut f = Vec::new();
                let mut steps = Vec::new();
                for (k, &len) in runs.iter().enumerate() {
                    if k > 0 { steps.push(f.len()); }
                    let on = start_on ^ (k % 2 == 1);
                    f.extend(std::iter::repeat_n(if on { hi } else { lo }, len));
                }
                let t = times(f.len(), rate);
                let s = ForceEventSettings { min_contact_s: 0.0, min_swing_s: 0.0, ..Default::default() };
                let e = contact_events("f", &t, &f, &s).expect("events");
                prop_assert_eq!(e.len(), steps.len());
                for (k, (&i, (kind, time))) in steps.iter().zip(e).enumerate() {
                    let up = !(start_on ^ (k % 2 == 1));
                    let want_kind = if up { EventKind::FootStrike } else { EventKind::FootOff };
                    prop_assert_eq!(kind, want_kind);
                    let frac = if up { (20.0 - lo) / (hi - lo) } else { (hi - 20.0) / (hi - lo) };
                    let want = t[i - 1] + frac / rate;
                    prop_assert!(time >= t[i - 1] && time <= t[i]);
                    prop_assert!((time - want).abs() < 1e-9, "{} vs {}", time, want);
                }
            }
        }
    }
}
