//! C3D files: markers, analog channels and force platforms (TYPE 2 and 4).
//!
//! Reading goes in three steps:
//! 1. our own bounds-checked walk of the header and parameter section
//!    ([`c3d_params`](crate)): magic byte, processor type, block pointers, every parameter
//!    record, and the size of the data section that the header and parameters imply. A file
//!    that fails here never reaches c3dio;
//! 2. c3dio (`C3d::from_bytes`) decodes the point and analog data (Intel/DEC/MIPS, integer or
//!    float storage, residuals, analog offset/scale/gen-scale), inside
//!    `std::panic::catch_unwind` as a last resort: c3dio 0.8 indexes slices directly and
//!    unwraps, so a panic is turned into a [`FormatError::C3d`] instead of aborting the
//!    caller (step 1 is designed so this should not happen);
//! 3. the force-platform parameters are read from our own parameter walk
//!    (`c3d_platforms`), because c3dio 0.8 loses TYPE-4 calibration matrices and stores
//!    channel numbers in a `u8`.

use crate::c3d_params::{parse_layout, Layout};
use crate::c3d_platforms::platforms;
use crate::{FormatError, MarkerTrial, Table, Units};
use std::path::Path;

/// Analog channels, scaled to physical units: `(raw - OFFSET) * SCALE * GEN_SCALE`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnalogData {
    /// Sampling rate, Hz.
    pub rate_hz: f64,
    /// Channel labels (ANALOG:LABELS).
    pub labels: Vec<String>,
    /// Channel units (ANALOG:UNITS), empty strings if absent.
    pub units: Vec<String>,
    /// Channel descriptions (ANALOG:DESCRIPTIONS), empty strings if absent.
    pub descriptions: Vec<String>,
    /// One vector per channel, all of length `n_samples`.
    pub channels: Vec<Vec<f64>>,
    /// Samples per channel.
    pub n_samples: usize,
}

impl AnalogData {
    /// The channel called `name` (first match).
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.labels
            .iter()
            .position(|l| l == name)
            .map(|i| self.channels[i].as_slice())
    }
}

/// One force platform as described by the FORCE_PLATFORM group.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcePlatform {
    /// FORCE_PLATFORM:TYPE (2 or 4; others are not loaded).
    pub kind: u16,
    /// CORNERS, laboratory frame, in the file's point units (as `MarkerTrial::units`).
    pub corners: [[f64; 3]; 4],
    /// ORIGIN as stored (plate frame, point units).
    pub origin: [f64; 3],
    /// 0-based analog channel indices of Fx Fy Fz Mx My Mz (from FORCE_PLATFORM:CHANNEL).
    pub channels: [usize; 6],
    /// CAL_MATRIX (row-major, `cal[i][j]` multiplies channel j into output i); TYPE 4 only.
    pub cal_matrix: Option<[[f64; 6]; 6]>,
    /// Factor from point units to metres (corners, origin).
    pub length_to_m: f64,
    /// Factor from the moment channels' unit to N·m (1e-3 for N·mm).
    pub moment_to_nm: f64,
}

/// How to remove the unloaded-plate offset before computing COP etc.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Baseline {
    /// No zeroing (as ezc3d and as the file's data are).
    #[default]
    None,
    /// Subtract the mean of the six (calibrated) channels over analog samples `start..end`.
    Samples {
        /// First analog sample (0-based).
        start: usize,
        /// One past the last analog sample.
        end: usize,
    },
    /// Use FORCE_PLATFORM:ZERO (first and last point frame, 1-based) when it names a range
    /// (`ZERO[1] >= ZERO[0] >= 1`); otherwise no zeroing ([`C3dTrial::offsets`] makes that,
    /// and a range outside the trial, an error).
    ZeroParameter,
    /// Find each plate's unloaded window (the quietest stretch of its vertical force among
    /// those that read less than [`UNLOADED_MAX_N`]; [`ForcePlatform::quietest_window`]) and
    /// subtract its mean when that is off zero ([`offset_is_off_zero`]).
    Quietest,
}

/// A stretch whose mean vertical force is below this (N, magnitude) may be an unloaded
/// plate's: [`Baseline::Quietest`] looks for its window among those.
pub const UNLOADED_MAX_N: f64 = 50.0;

/// Length of the window [`Baseline::Quietest`] looks for, s.
pub const QUIET_WINDOW_S: f64 = 0.25;

/// Whether an unloaded reading (mean `fz` with standard deviation `sd` over `n` samples,
/// N) is off zero: its magnitude above 0.5 N and above three standard errors.
pub fn offset_is_off_zero(fz: f64, sd: f64, n: usize) -> bool {
    fz.abs() > 0.5 && fz.abs() > 3.0 * sd / (n.max(1) as f64).sqrt()
}

/// The offset of one plate: where it was measured and whether it was removed.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlateOffset {
    /// Platform number (1-based, as `fp<k>`).
    pub platform: usize,
    /// How the window was chosen: `none`, `samples`, `FORCE_PLATFORM:ZERO`, `quietest`.
    pub how: &'static str,
    /// The window, analog samples `start..end` (None: no window).
    pub window: Option<(usize, usize)>,
    /// Its time span, s (from the trial's first frame).
    pub window_s: Option<(f64, f64)>,
    /// Mean vertical force (plate frame) over the window before any removal, N.
    pub fz_mean: f64,
    /// Its standard deviation over the window, N.
    pub fz_sd: f64,
    /// Whether the six channels' means over the window were subtracted.
    pub removed: bool,
    /// The six channels' means subtracted (Fx Fy Fz Mx My Mz, calibrated, file units; zero
    /// when not removed).
    pub subtracted: [f64; 6],
}

/// Options of the force-platform computation.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformOptions {
    /// Below this vertical (plate-normal) force, N, COP and free moment are NaN.
    pub threshold_n: f64,
    /// Offset removal.
    pub baseline: Baseline,
}

impl Default for PlatformOptions {
    fn default() -> Self {
        PlatformOptions {
            threshold_n: 20.0,
            baseline: Baseline::None,
        }
    }
}

/// Force-platform output per sample, laboratory frame, SI units.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlatformData {
    /// Sampling rate, Hz.
    pub rate_hz: f64,
    /// Time of sample 0, s (same origin as [`MarkerTrial::time`]).
    pub start_time: f64,
    /// Ground reaction force on the subject, N.
    pub force: Vec<[f64; 3]>,
    /// Moment about the centre of the plate surface (mean of the corners), N·m.
    pub moment: Vec<[f64; 3]>,
    /// Centre of pressure, m; NaN below the threshold.
    pub cop: Vec<[f64; 3]>,
    /// Free moment (about the COP, along the plate normal), N·m; NaN below the threshold.
    pub free_moment: Vec<[f64; 3]>,
    /// Vertical force in the plate frame, N (used for the threshold), unmasked.
    pub fz_plate: Vec<f64>,
    /// Whether the plate is loaded (|plate Fz| >= threshold).
    pub loaded: Vec<bool>,
}

impl PlatformData {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.force.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.force.is_empty()
    }

    /// Index of the sample with the largest |plate Fz|.
    pub fn peak_sample(&self) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, f) in self.fz_plate.iter().enumerate() {
            if f.is_finite() && best.is_none_or(|(_, b)| f.abs() > b) {
                best = Some((i, f.abs()));
            }
        }
        best.map(|b| b.0)
    }

    /// Linear interpolation to `rate_hz` (e.g. the marker rate), same start time. When the
    /// analog rate is an integer multiple of `rate_hz` this picks the samples aligned with
    /// each frame exactly (no averaging, no filtering: low-pass first if aliasing matters).
    /// A masked (NaN) neighbour makes an interpolated COP NaN.
    pub fn resample_to(&self, rate_hz: f64) -> PlatformData {
        let n = self.len();
        if n == 0 || !(rate_hz > 0.0) || !(self.rate_hz > 0.0) {
            return PlatformData {
                rate_hz,
                start_time: self.start_time,
                ..Default::default()
            };
        }
        let ratio = self.rate_hz / rate_hz;
        let m = ((n - 1) as f64 / ratio + 1e-9).floor() as usize + 1;
        let pick = |k: usize| -> (usize, f64) {
            let x = k as f64 * ratio;
            let i = (x + 1e-9).floor() as usize;
            let frac = x - i as f64;
            if frac < 1e-9 || i + 1 >= n {
                (i.min(n - 1), 0.0)
            } else {
                (i, frac)
            }
        };
        let lerp3 = |v: &[[f64; 3]], i: usize, f: f64| -> [f64; 3] {
            if f == 0.0 {
                v[i]
            } else {
                let (a, b) = (v[i], v[i + 1]);
                [
                    a[0] + f * (b[0] - a[0]),
                    a[1] + f * (b[1] - a[1]),
                    a[2] + f * (b[2] - a[2]),
                ]
            }
        };
        let mut out = PlatformData {
            rate_hz,
            start_time: self.start_time,
            ..Default::default()
        };
        for k in 0..m {
            let (i, f) = pick(k);
            out.force.push(lerp3(&self.force, i, f));
            out.moment.push(lerp3(&self.moment, i, f));
            out.cop.push(lerp3(&self.cop, i, f));
            out.free_moment.push(lerp3(&self.free_moment, i, f));
            let fz = if f == 0.0 {
                self.fz_plate[i]
            } else {
                self.fz_plate[i] + f * (self.fz_plate[i + 1] - self.fz_plate[i])
            };
            out.fz_plate.push(fz);
            out.loaded.push(if f == 0.0 {
                self.loaded[i]
            } else {
                self.loaded[i] && self.loaded[i + 1]
            });
        }
        out
    }
}

type M3 = [[f64; 3]; 3];

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        [f64::NAN; 3]
    }
}
fn mul(r: &M3, v: [f64; 3]) -> [f64; 3] {
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

impl ForcePlatform {
    /// Rotation plate → laboratory (columns = plate axes in the lab) and the centre of the
    /// plate surface (mean of the corners) in metres. Plate axes from CORNERS:
    /// x ∥ c1 − c2, y ⟂ x in the plate plane towards c1 − c4, z = x × y.
    pub fn frame(&self) -> (M3, [f64; 3]) {
        let c = &self.corners;
        let x = sub(c[0], c[1]);
        let y0 = sub(c[0], c[3]);
        let z = cross(x, y0);
        let y = cross(z, x);
        let (x, y, z) = (norm(x), norm(y), norm(z));
        let r = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]];
        let s = self.length_to_m;
        let mut centre = [0.0; 3];
        for corner in c {
            for a in 0..3 {
                centre[a] += corner[a] * s / 4.0;
            }
        }
        (r, centre)
    }

    /// Centre of the plate surface in the file's point units.
    pub fn centre(&self) -> [f64; 3] {
        let mut m = [0.0; 3];
        for c in &self.corners {
            for a in 0..3 {
                m[a] += c[a] / 4.0;
            }
        }
        m
    }

    /// The six analog channels of the plate (empty where a channel is absent).
    fn channel_slices<'a>(&self, analog: &'a AnalogData) -> [&'a [f64]; 6] {
        self.channels
            .map(|c| analog.channels.get(c).map_or(&[][..], |v| v.as_slice()))
    }

    /// The calibrated channels (F, M₀) of analog sample `i` (TYPE 4: `CAL_MATRIX` · c).
    fn calibrated(&self, ch: &[&[f64]; 6], i: usize) -> [f64; 6] {
        let mut v = [0.0; 6];
        for j in 0..6 {
            v[j] = ch[j].get(i).copied().unwrap_or(f64::NAN);
        }
        if let (4, Some(cal)) = (self.kind, &self.cal_matrix) {
            let mut o = [0.0; 6];
            for (a, row) in cal.iter().enumerate() {
                o[a] = row.iter().zip(&v).map(|(c, x)| c * x).sum();
            }
            v = o;
        }
        v
    }

    /// The quietest stretch of the plate's vertical force (calibrated Fz, plate frame) that
    /// reads less than [`UNLOADED_MAX_N`]: of the windows of [`QUIET_WINDOW_S`] (at least
    /// two samples; the whole trial if shorter) at steps of a quarter window, the one with
    /// the smallest standard deviation (the first of equals). None when every window reads
    /// more (a plate loaded throughout) or there are no samples.
    pub fn quietest_window(&self, analog: &AnalogData) -> Option<(usize, usize)> {
        let n = analog.n_samples;
        if n == 0 {
            return None;
        }
        let ch = self.channel_slices(analog);
        let len = ((QUIET_WINDOW_S * analog.rate_hz).round() as usize)
            .clamp(2, n.max(2))
            .min(n);
        let (mut s1, mut s2) = (vec![0.0; n + 1], vec![0.0; n + 1]);
        for i in 0..n {
            let fz = self.calibrated(&ch, i)[2];
            s1[i + 1] = s1[i] + fz;
            s2[i + 1] = s2[i] + fz * fz;
        }
        let step = (len / 4).max(1);
        let mut best: Option<(usize, f64)> = None;
        let mut a = 0;
        while a + len <= n {
            let k = len as f64;
            let mean = (s1[a + len] - s1[a]) / k;
            let var = ((s2[a + len] - s2[a]) / k - mean * mean).max(0.0);
            if mean.abs() < UNLOADED_MAX_N && best.is_none_or(|(_, v)| var < v) {
                best = Some((a, var));
            }
            a += step;
        }
        best.map(|(a, _)| (a, a + len))
    }

    /// The plate's offset under `baseline` (`zero_frames` = FORCE_PLATFORM:ZERO, `spf` the
    /// analog samples per point frame; `platform` = 0, set by the caller). An explicit window
    /// ([`Baseline::Samples`], [`Baseline::ZeroParameter`]) is always removed and must lie in
    /// the trial: an error (the message) when it does not, or when ZERO names no range;
    /// [`Baseline::Quietest`] removes its window's mean only when [`offset_is_off_zero`].
    pub fn offset(
        &self,
        analog: &AnalogData,
        baseline: &Baseline,
        zero_frames: [u16; 2],
        spf: usize,
    ) -> Result<PlateOffset, String> {
        let n = analog.n_samples;
        let (how, window) = match *baseline {
            Baseline::None => ("none", None),
            Baseline::Samples { start, end } => ("samples", Some((start, end))),
            Baseline::ZeroParameter => {
                let (a, b) = (zero_frames[0] as usize, zero_frames[1] as usize);
                if !(a >= 1 && b >= a) {
                    return Err(format!(
                        "FORCE_PLATFORM:ZERO is [{a}, {b}], which names no frames to zero on"
                    ));
                }
                ("FORCE_PLATFORM:ZERO", Some(((a - 1) * spf, b * spf)))
            }
            Baseline::Quietest => ("quietest", self.quietest_window(analog)),
        };
        let mut out = PlateOffset {
            platform: 0,
            how,
            window,
            window_s: None,
            fz_mean: f64::NAN,
            fz_sd: f64::NAN,
            removed: false,
            subtracted: [0.0; 6],
        };
        let Some((a, b)) = window else {
            return Ok(out);
        };
        if !(a < b && b <= n) {
            let spf = spf.max(1);
            return Err(format!(
                "the baseline window, analog samples {a}..{b} (point frames {}–{}), is not \
                 inside the trial's {n} samples ({} frames)",
                a / spf + 1,
                b.div_ceil(spf),
                n / spf
            ));
        }
        let ch = self.channel_slices(analog);
        let k = (b - a) as f64;
        let mut mean = [0.0; 6];
        for i in a..b {
            let v = self.calibrated(&ch, i);
            for j in 0..6 {
                mean[j] += v[j] / k;
            }
        }
        let var = (a..b)
            .map(|i| (self.calibrated(&ch, i)[2] - mean[2]).powi(2))
            .sum::<f64>()
            / k;
        out.fz_mean = mean[2];
        out.fz_sd = var.sqrt();
        out.removed = how != "quietest" || offset_is_off_zero(mean[2], out.fz_sd, b - a);
        if out.removed {
            out.subtracted = mean;
        }
        Ok(out)
    }

    /// Force, moment, COP and free moment for every analog sample. See the crate
    /// documentation for the equations. `zero_frames` is FORCE_PLATFORM:ZERO (used by
    /// [`Baseline::ZeroParameter`]), `spf` the analog samples per point frame. A baseline
    /// that [`ForcePlatform::offset`] refuses zeroes nothing here ([`C3dTrial::offsets`]
    /// reports it).
    pub fn compute(
        &self,
        analog: &AnalogData,
        opts: &PlatformOptions,
        zero_frames: [u16; 2],
        spf: usize,
    ) -> PlatformData {
        let base = self
            .offset(analog, &opts.baseline, zero_frames, spf)
            .map_or([0.0; 6], |o| o.subtracted);
        self.compute_with(analog, opts.threshold_n, base)
    }

    /// [`ForcePlatform::compute`] with the six channels' offset `base` subtracted and
    /// `threshold_n` deciding "loaded" on the offset-free vertical force.
    pub fn compute_with(
        &self,
        analog: &AnalogData,
        threshold_n: f64,
        base: [f64; 6],
    ) -> PlatformData {
        let n = analog.n_samples;
        let ch = self.channel_slices(analog);
        let raw = |i: usize| self.calibrated(&ch, i);
        let (r, centre) = self.frame();
        let s = self.length_to_m;
        let mut o = [self.origin[0] * s, self.origin[1] * s, self.origin[2] * s];
        if o[2] > 0.0 {
            // ORIGIN is the vector from the surface centre to the transducer origin with the
            // plate z axis pointing down; vendors store it with either sign (as ezc3d, we
            // take the one with z <= 0).
            o = [-o[0], -o[1], -o[2]];
        }
        let mut out = PlatformData {
            rate_hz: analog.rate_hz,
            ..Default::default()
        };
        for i in 0..n {
            let v = raw(i);
            let f = [v[0] - base[0], v[1] - base[1], v[2] - base[2]];
            let m0 = [
                (v[3] - base[3]) * self.moment_to_nm,
                (v[4] - base[4]) * self.moment_to_nm,
                (v[5] - base[5]) * self.moment_to_nm,
            ];
            // Moment about the surface centre: M_c = M_o + F × o.
            let fxo = cross(f, o);
            let m = [m0[0] + fxo[0], m0[1] + fxo[1], m0[2] + fxo[2]];
            let loaded = f[2].abs() >= threshold_n;
            let (cop, tz) = if loaded {
                let cx = -m[1] / f[2];
                let cy = m[0] / f[2];
                let tz = m[2] - (cx * f[1] - cy * f[0]);
                let c = mul(&r, [cx, cy, 0.0]);
                (
                    [c[0] + centre[0], c[1] + centre[1], c[2] + centre[2]],
                    mul(&r, [0.0, 0.0, tz]),
                )
            } else {
                ([f64::NAN; 3], [f64::NAN; 3])
            };
            out.force.push(mul(&r, f));
            out.moment.push(mul(&r, m));
            out.cop.push(cop);
            out.free_moment.push(tz);
            out.fz_plate.push(f[2]);
            out.loaded.push(loaded);
        }
        out
    }
}

/// A C3D file as read.
#[derive(Debug, Clone, PartialEq)]
pub struct C3dTrial {
    /// Marker trajectories (all POINT entries, including virtual points), file units;
    /// a negative residual (gap) is NaN.
    pub markers: MarkerTrial,
    /// POINT:DESCRIPTIONS, one per marker (empty strings if absent).
    pub descriptions: Vec<String>,
    /// Residual per frame and marker (frame-major like `markers.positions`); negative = gap.
    pub residuals: Vec<f32>,
    /// ANALOG:RATE, Hz (0 without analogs).
    pub analog_rate_hz: f64,
    /// Analog channels, scaled.
    pub analog: AnalogData,
    /// Force platforms of TYPE 2 and 4, in FORCE_PLATFORM order.
    pub platforms: Vec<ForcePlatform>,
    /// 1-based numbers (in FORCE_PLATFORM order) of the platforms that were skipped because
    /// their TYPE is not 2 or 4, with that type.
    pub skipped_platforms: Vec<(usize, i32)>,
    /// FORCE_PLATFORM:ZERO ([0, 0] if absent).
    pub zero: [u16; 2],
    /// Analog samples per point frame.
    pub samples_per_frame: usize,
    /// MANUFACTURER:COMPANY and SOFTWARE, if present.
    pub manufacturer: String,
}

impl C3dTrial {
    /// Force-platform data of platform `k` (0-based) at the analog rate.
    pub fn platform_data(&self, k: usize, opts: &PlatformOptions) -> Option<PlatformData> {
        let p = self.platforms.get(k)?;
        let mut d = p.compute(&self.analog, opts, self.zero, self.samples_per_frame);
        d.start_time = self.markers.time(0);
        Some(d)
    }

    /// Each platform's offset under `opts.baseline` ([`ForcePlatform::offset`]), strictly:
    /// a window outside the trial, or `FORCE_PLATFORM:ZERO` naming no range, is an error
    /// naming `file` and the platform.
    pub fn offsets(
        &self,
        opts: &PlatformOptions,
        file: &str,
    ) -> Result<Vec<PlateOffset>, FormatError> {
        let (t0, rate) = (self.markers.time(0), self.analog_rate_hz);
        self.platforms
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let mut o = p
                    .offset(
                        &self.analog,
                        &opts.baseline,
                        self.zero,
                        self.samples_per_frame,
                    )
                    .map_err(|m| FormatError::c3d(file, format!("force platform {}", k + 1), m))?;
                o.platform = k + 1;
                if rate > 0.0 {
                    o.window_s = o
                        .window
                        .map(|(a, b)| (t0 + a as f64 / rate, t0 + b as f64 / rate));
                }
                Ok(o)
            })
            .collect()
    }

    /// Platform `k`'s data with the offset `offset` removed (see [`C3dTrial::offsets`]).
    pub fn platform_data_with(
        &self,
        k: usize,
        threshold_n: f64,
        offset: &PlateOffset,
    ) -> Option<PlatformData> {
        let p = self.platforms.get(k)?;
        let mut d = p.compute_with(&self.analog, threshold_n, offset.subtracted);
        d.start_time = self.markers.time(0);
        Some(d)
    }
}

/// Reads a C3D file.
pub fn read(path: impl AsRef<Path>) -> Result<C3dTrial, FormatError> {
    let path = path.as_ref();
    let bytes = crate::limits::read_limited(
        path,
        crate::MAX_DATA_FILE_BYTES,
        "formats::MAX_DATA_FILE_BYTES",
    )?;
    parse(&bytes, &path.display().to_string())
}

fn strings(
    l: &Layout,
    group: &str,
    name: &str,
    file: &str,
    utf8_required: bool,
) -> Result<Vec<String>, FormatError> {
    let mut out = Vec::new();
    let mut keys = vec![format!("{group}:{name}")];
    for k in 2..=99 {
        let key = format!("{group}:{name}{k}");
        if l.get(&key).is_some() {
            keys.push(key);
        } else {
            break;
        }
    }
    for key in keys {
        let Some(v) = l.byte_strings(&key) else {
            if l.get(&key).is_some() {
                return Err(FormatError::c3d(
                    file,
                    format!("parameter {key}"),
                    "not a character parameter",
                ));
            }
            continue;
        };
        for (i, s) in v.into_iter().enumerate() {
            match String::from_utf8(s) {
                Ok(s) => out.push(s),
                Err(e) if utf8_required => {
                    return Err(FormatError::c3d(
                        file,
                        format!("parameter {key}"),
                        format!(
                            "entry {} is not valid UTF-8 text ({})",
                            i + 1,
                            e.utf8_error()
                        ),
                    ))
                }
                Err(e) => out.push(String::from_utf8_lossy(e.as_bytes()).into_owned()),
            }
        }
    }
    Ok(out)
}

/// The numeric parameters of one group (e.g. `PROCESSING`: Bodymass, Height, LegLength,
/// KneeWidth, … as Vicon writes them), each parameter's first value, keyed by the
/// parameter's name in upper case (C3D stores names in upper case). Character parameters
/// and parameters with no value are left out; an absent group gives an empty map.
pub fn group_numbers(
    path: impl AsRef<Path>,
    group: &str,
) -> Result<std::collections::BTreeMap<String, f64>, FormatError> {
    let path = path.as_ref();
    let bytes = crate::limits::read_limited(
        path,
        crate::MAX_DATA_FILE_BYTES,
        "formats::MAX_DATA_FILE_BYTES",
    )?;
    let l = parse_layout(&bytes, &path.display().to_string())?;
    let prefix = format!("{}:", group.to_ascii_uppercase());
    let mut out = std::collections::BTreeMap::new();
    for key in l.params.keys() {
        if let Some(name) = key.strip_prefix(&prefix) {
            if let Some(v) = l.numbers(key).and_then(|v| v.first().copied()) {
                out.insert(name.to_string(), v);
            }
        }
    }
    Ok(out)
}

/// Parses C3D bytes; `file` names the source in errors.
pub fn parse(bytes: &[u8], file: &str) -> Result<C3dTrial, FormatError> {
    let l = parse_layout(bytes, file)?;
    let sizes = Sizes::of(&l, bytes.len(), file)?;
    let points = PointLabels::of(&l, file, sizes.used)?;
    check_for_c3dio(&l, file)?;
    let c3d = decode(bytes, file)?;
    let (markers, residuals) = markers(&c3d, &l, &sizes, &points, file)?;
    let (analog, analog_rate_hz) = analog(&c3d, &l, &sizes, markers.n_frames, file)?;
    let (platforms, skipped, zero) = platforms(&l, file, &analog, points.units, points.factor)?;
    let manufacturer = ["MANUFACTURER:COMPANY", "MANUFACTURER:SOFTWARE"]
        .iter()
        .filter_map(|k| l.byte_strings(k))
        .flatten()
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join(" / ");
    Ok(C3dTrial {
        markers,
        descriptions: points.descriptions,
        residuals,
        analog_rate_hz,
        analog,
        platforms,
        skipped_platforms: skipped,
        zero,
        samples_per_frame: sizes.spf,
        manufacturer,
    })
}

/// The sizes implied by the header and the parameters, checked against each other and
/// against the file's length.
struct Sizes {
    /// Points (`POINT:USED`, equal to the header's count).
    used: usize,
    /// Analog channels (`ANALOG:USED`) and samples per frame of each (0 without channels).
    analog_used: usize,
    spf: usize,
    /// Frames (`POINT:FRAMES` where given, else the header's range).
    frames: usize,
}

impl Sizes {
    fn of(l: &Layout, file_len: usize, file: &str) -> Result<Sizes, FormatError> {
        let e = |loc: &str, msg: String| FormatError::c3d(file, loc, msg);
        let used = l.number("POINT:USED", true).unwrap_or(0.0) as usize;
        if used != l.n_points {
            return Err(e(
                "parameter POINT:USED",
                format!("{used} points but the header says {}", l.n_points),
            ));
        }
        let analog_used = l.number("ANALOG:USED", true).unwrap_or(0.0) as usize;
        let spf = if analog_used == 0 { 0 } else { l.analog_spf };
        if analog_used * spf != l.analog_per_frame {
            return Err(e(
                "parameter ANALOG:USED",
                format!(
                    "{analog_used} channels x {spf} samples per frame but the header says {} analog values per frame",
                    l.analog_per_frame
                ),
            ));
        }
        let float = l.scale < 0.0;
        let word = if float { 4 } else { 2 };
        let bytes_per_frame = l.n_points * 4 * word + l.analog_per_frame * word;
        if bytes_per_frame == 0 {
            return Err(e("header", "no points and no analog channels".into()));
        }
        if l.last_frame < l.first_frame || l.first_frame == 0 {
            return Err(e(
                "header",
                format!(
                    "frames {}..{} are not a valid range",
                    l.first_frame, l.last_frame
                ),
            ));
        }
        let header_frames = l.last_frame - l.first_frame + 1;
        let frames = match l.number("POINT:FRAMES", true) {
            Some(v) if v >= 1.0 => v as usize,
            _ => header_frames,
        };
        let data_off = 512 * (l.data_start - 1);
        let data_len = file_len - data_off;
        let need = frames.max(header_frames).checked_mul(bytes_per_frame);
        match need {
            Some(n) if n <= data_len => {}
            _ => {
                return Err(e(
                    &format!("byte offset {data_off}"),
                    format!(
                        "{} frames x {bytes_per_frame} bytes need {} bytes of data, the file has {data_len} (truncated?)",
                        frames.max(header_frames),
                        need.map_or("too many".to_string(), |n| n.to_string())
                    ),
                ))
            }
        }
        if !(l.rate.is_finite() && l.rate > 0.0) {
            return Err(e("header word 11", format!("point rate {} Hz", l.rate)));
        }
        Ok(Sizes {
            used,
            analog_used,
            spf,
            frames,
        })
    }
}

/// The points' labels (`point<i>` where empty), descriptions and length unit.
struct PointLabels {
    labels: Vec<String>,
    descriptions: Vec<String>,
    units: Units,
    /// Factor from the file's unit to `units`.
    factor: f64,
}

impl PointLabels {
    fn of(l: &Layout, file: &str, used: usize) -> Result<PointLabels, FormatError> {
        let e = |loc: &str, msg: String| FormatError::c3d(file, loc, msg);
        let mut labels = strings(l, "POINT", "LABELS", file, true)?;
        if labels.len() < used {
            return Err(e(
                "parameter POINT:LABELS",
                format!("{} labels for {used} points", labels.len()),
            ));
        }
        labels.truncate(used);
        for (i, lab) in labels.iter_mut().enumerate() {
            if lab.is_empty() {
                *lab = format!("point{}", i + 1);
            }
        }
        let mut descriptions = strings(l, "POINT", "DESCRIPTIONS", file, false)?;
        descriptions.resize(used, String::new());
        let unit_str = strings(l, "POINT", "UNITS", file, false)?
            .into_iter()
            .next()
            .unwrap_or_default();
        let (units, factor) = if unit_str.is_empty() {
            (Units::M, 1.0)
        } else {
            Units::parse_with_factor(&unit_str).ok_or_else(|| {
                e(
                    "parameter POINT:UNITS",
                    format!("unknown length unit `{unit_str}`"),
                )
            })?
        };
        Ok(PointLabels {
            labels,
            descriptions,
            units,
            factor,
        })
    }
}

/// Most events c3dio 0.8 can take: it reads event k's time at header bytes
/// `304 + 4k .. 308 + 4k` of the 512-byte header, so `EVENT:USED` ≥ 53 indexes past it.
pub const MAX_C3D_EVENTS: i64 = 52;

/// The parameters c3dio 0.8 trusts without checking (and panics on), checked first:
/// `EVENT:USED` (a count from 0 to [`MAX_C3D_EVENTS`]).
fn check_for_c3dio(l: &Layout, file: &str) -> Result<(), FormatError> {
    if let Some(p) = l.get("EVENT:USED") {
        // c3dio takes it as one signed 16-bit integer (any other kind is its own error)
        if p.kind == 2 && p.data.len() == 2 {
            let n = i64::from(l.proc_.i16([p.data[0], p.data[1]]));
            if !(0..=MAX_C3D_EVENTS).contains(&n) {
                return Err(FormatError::c3d(
                    file,
                    "parameter EVENT:USED",
                    format!(
                        "{n} events: not a count from 0 to {MAX_C3D_EVENTS} (the C3D header holds the event times; the C3D decoder reads at most {MAX_C3D_EVENTS})"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Serialises the swaps of the process-wide panic hook around [`decode`].
static PANIC_HOOK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The data section decoded by c3dio (its panics caught and reported as errors, without
/// the panic message printed on stderr: the panic hook is silenced around the call).
fn decode(bytes: &[u8], file: &str) -> Result<c3dio::C3d, FormatError> {
    let e = |msg: String| FormatError::c3d(file, "data", msg);
    // the parse error is boxed: it is large, and only its Debug text is used
    let result = {
        let _guard = PANIC_HOOK
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            c3dio::C3d::from_bytes(bytes).map_err(Box::new)
        }));
        std::panic::set_hook(previous);
        r
    };
    result
        .map_err(|_| e("the C3D decoder (c3dio) failed on this file's data or parameters".into()))?
        .map_err(|er| e(format!("c3dio: {er:?}")))
}

/// The marker trial (a point with a negative residual or a non-finite coordinate is a gap)
/// and the residuals, frame-major.
fn markers(
    c3d: &c3dio::C3d,
    l: &Layout,
    sizes: &Sizes,
    points: &PointLabels,
    file: &str,
) -> Result<(MarkerTrial, Vec<f32>), FormatError> {
    let e = |msg: String| FormatError::c3d(file, "data", msg);
    let (used, ufac) = (sizes.used, points.factor);
    let pts = &c3d.points;
    if pts.cols() != used && used > 0 {
        return Err(e(format!(
            "c3dio decoded {} points, expected {used}",
            pts.cols()
        )));
    }
    let n_frames = if used > 0 {
        pts.rows()
    } else {
        c3d.analog.rows() / sizes.spf.max(1)
    };
    if n_frames != sizes.frames {
        return Err(e(format!(
            "decoded {n_frames} frames, the file declares {}",
            sizes.frames
        )));
    }
    let mut positions = Vec::with_capacity(n_frames * used);
    let mut residuals = Vec::with_capacity(n_frames * used);
    for k in 0..n_frames {
        for j in 0..used {
            let mp = pts[(k, j)];
            residuals.push(mp.residual);
            if mp.residual < 0.0 || mp.point.iter().any(|v| !v.is_finite()) {
                positions.push([f64::NAN; 3]);
            } else {
                positions.push([
                    mp.point[0] as f64 * ufac,
                    mp.point[1] as f64 * ufac,
                    mp.point[2] as f64 * ufac,
                ]);
            }
        }
    }
    let markers = MarkerTrial {
        rate_hz: l.rate as f64,
        units: points.units,
        labels: points.labels.clone(),
        first_frame: l.first_frame,
        n_frames,
        positions,
    };
    Ok((markers, residuals))
}

/// The analog channels of `n_frames` frames (empty without channels) and their rate, which
/// must be the point rate times the samples per frame.
fn analog(
    c3d: &c3dio::C3d,
    l: &Layout,
    sizes: &Sizes,
    n_frames: usize,
    file: &str,
) -> Result<(AnalogData, f64), FormatError> {
    let e = |loc: &str, msg: String| FormatError::c3d(file, loc, msg);
    let (analog_used, spf) = (sizes.analog_used, sizes.spf);
    if analog_used == 0 {
        return Ok((AnalogData::default(), 0.0));
    }
    let analog_rate_hz = c3d.analog.rate as f64;
    if c3d.analog.cols() != analog_used || c3d.analog.rows() != n_frames * spf {
        return Err(e(
            "data",
            format!(
                "c3dio decoded {} x {} analog values, expected {} x {analog_used}",
                c3d.analog.rows(),
                c3d.analog.cols(),
                n_frames * spf
            ),
        ));
    }
    let expected_rate = l.rate as f64 * spf as f64;
    if !(analog_rate_hz > 0.0) || (analog_rate_hz - expected_rate).abs() > 1e-3 * expected_rate {
        return Err(e(
            "parameter ANALOG:RATE",
            format!(
                "{analog_rate_hz} Hz, but {spf} samples per frame at {} Hz",
                l.rate
            ),
        ));
    }
    let mut al = strings(l, "ANALOG", "LABELS", file, true)?;
    al.resize(analog_used, String::new());
    for (i, a) in al.iter_mut().enumerate() {
        if a.is_empty() {
            *a = format!("channel{}", i + 1);
        }
    }
    let mut au = strings(l, "ANALOG", "UNITS", file, false)?;
    au.resize(analog_used, String::new());
    let mut ad = strings(l, "ANALOG", "DESCRIPTIONS", file, false)?;
    ad.resize(analog_used, String::new());
    let n = c3d.analog.rows();
    let mut channels = vec![Vec::with_capacity(n); analog_used];
    for r in 0..n {
        for (c, ch) in channels.iter_mut().enumerate() {
            ch.push(c3d.analog[(r, c)]);
        }
    }
    let analog = AnalogData {
        rate_hz: analog_rate_hz,
        labels: al,
        units: au,
        descriptions: ad,
        channels,
        n_samples: n,
    };
    Ok((analog, analog_rate_hz))
}

/// The platforms in OpenSim's external-loads convention at the analog rate, default options
/// (see [`to_forces_table_with`]).
pub fn to_forces_table(trial: &C3dTrial) -> Table {
    to_forces_table_with(trial, &PlatformOptions::default())
}

/// The platforms in OpenSim's external-loads convention at the analog rate: `time`, then per
/// platform k (1-based) `fp<k>_vx _vy _vz` (N), `fp<k>_px _py _pz` (COP, m) and
/// `fp<k>_torque_x _y _z` (free moment, N·m), laboratory frame. Samples where the plate is
/// unloaded (|Fz| below `opts.threshold_n`) are written as zero force, COP and torque, as
/// OpenSim expects. Time starts at [`MarkerTrial::time`]`(0)`.
pub fn to_forces_table_with(trial: &C3dTrial, opts: &PlatformOptions) -> Table {
    let data = (0..trial.platforms.len())
        .filter_map(|k| trial.platform_data(k, opts))
        .collect();
    table_of(trial, data)
}

/// [`to_forces_table_with`], strictly: the offsets resolved by [`C3dTrial::offsets`] (an
/// error naming `file` and the platform for a window outside the trial) and returned with
/// the table.
pub fn forces_table(
    trial: &C3dTrial,
    opts: &PlatformOptions,
    file: &str,
) -> Result<(Table, Vec<PlateOffset>), FormatError> {
    let offsets = trial.offsets(opts, file)?;
    let data = offsets
        .iter()
        .enumerate()
        .filter_map(|(k, o)| trial.platform_data_with(k, opts.threshold_n, o))
        .collect();
    Ok((table_of(trial, data), offsets))
}

/// The external-loads table of the platforms' data (one per platform, in order).
fn table_of(trial: &C3dTrial, data: Vec<PlatformData>) -> Table {
    let n = trial.analog.n_samples;
    let t0 = trial.markers.time(0);
    let rate = trial.analog_rate_hz;
    let mut t = Table {
        labels: vec!["time".into()],
        columns: vec![(0..n).map(|i| t0 + i as f64 / rate).collect()],
        header: Vec::new(),
        in_degrees: Some(false),
    };
    for (k, d) in data.iter().enumerate() {
        let p = k + 1;
        let mut cols: Vec<(String, Vec<f64>)> = Vec::new();
        for (name, src) in [("vx", 0), ("vy", 1), ("vz", 2)] {
            cols.push((
                format!("fp{p}_{name}"),
                (0..n)
                    .map(|i| if d.loaded[i] { d.force[i][src] } else { 0.0 })
                    .collect(),
            ));
        }
        for (name, src) in [("px", 0), ("py", 1), ("pz", 2)] {
            cols.push((
                format!("fp{p}_{name}"),
                (0..n)
                    .map(|i| if d.loaded[i] { d.cop[i][src] } else { 0.0 })
                    .collect(),
            ));
        }
        for (name, src) in [("x", 0), ("y", 1), ("z", 2)] {
            cols.push((
                format!("fp{p}_torque_{name}"),
                (0..n)
                    .map(|i| {
                        if d.loaded[i] {
                            d.free_moment[i][src]
                        } else {
                            0.0
                        }
                    })
                    .collect(),
            ));
        }
        for (l, c) in cols {
            t.labels.push(l);
            t.columns.push(c);
        }
    }
    t
}
