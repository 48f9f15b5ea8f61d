//! Step 3 of reading a C3D file ([`crate::c3d`]): the force platforms from the
//! `FORCE_PLATFORM` parameters of our own parameter walk ([`crate::c3d_params`]), because
//! c3dio 0.8 loses TYPE-4 calibration matrices and stores channel numbers in a `u8`.

use crate::c3d::{AnalogData, ForcePlatform};
use crate::c3d_params::Layout;
use crate::{FormatError, Units};

type Platforms = (Vec<ForcePlatform>, Vec<(usize, i32)>, [u16; 2]);

/// The force platforms of TYPE 2 and 4, the (1-based index, TYPE) of those skipped, and
/// `FORCE_PLATFORM:ZERO`; lengths in `units` (file unit × `ufac`).
pub(crate) fn platforms(
    l: &Layout,
    file: &str,
    analog: &AnalogData,
    units: Units,
    ufac: f64,
) -> Result<Platforms, FormatError> {
    let used = l.number("FORCE_PLATFORM:USED", true).unwrap_or(0.0) as usize;
    let zero = l
        .numbers("FORCE_PLATFORM:ZERO")
        .map(|v| {
            [
                v.first().map_or(0, |&x| x as i64 as u16),
                v.get(1).map_or(0, |&x| x as i64 as u16),
            ]
        })
        .unwrap_or([0, 0]);
    if used == 0 {
        return Ok((Vec::new(), Vec::new(), zero));
    }
    let params = PlatformParams::of(l, file, used)?;
    // Moment unit: from the Mx channel's ANALOG:UNITS if it names one, else force x length.
    let length_to_m = units.to_metres() * ufac;
    let mut out = Vec::new();
    let mut skipped = Vec::new();
    for k in 0..used {
        let t = params.types[k] as i32;
        if t != 2 && t != 4 {
            skipped.push((k + 1, t));
            continue;
        }
        out.push(params.platform(k, t, analog, ufac, length_to_m)?);
    }
    Ok((out, skipped, zero))
}

/// The `FORCE_PLATFORM` parameters of `used` platforms, their sizes checked.
struct PlatformParams<'f> {
    file: &'f str,
    types: Vec<f64>,
    corners: Vec<f64>,
    origins: Vec<f64>,
    /// `CHANNEL` values, `per` a platform.
    chans: Vec<f64>,
    per: usize,
    cal: Option<Vec<f64>>,
    cal_dims: Vec<usize>,
}

/// The error of parameter `FORCE_PLATFORM:<p>`.
fn platform_error(file: &str, p: &str, msg: String) -> FormatError {
    FormatError::c3d(file, format!("parameter FORCE_PLATFORM:{p}"), msg)
}

impl<'f> PlatformParams<'f> {
    fn of(l: &Layout, file: &'f str, used: usize) -> Result<PlatformParams<'f>, FormatError> {
        let e = |p: &str, msg: String| platform_error(file, p, msg);
        let types = l
            .numbers("FORCE_PLATFORM:TYPE")
            .ok_or_else(|| e("TYPE", "missing".into()))?;
        let corners = l
            .numbers("FORCE_PLATFORM:CORNERS")
            .ok_or_else(|| e("CORNERS", "missing".into()))?;
        let origins = l
            .numbers("FORCE_PLATFORM:ORIGIN")
            .ok_or_else(|| e("ORIGIN", "missing".into()))?;
        let chan_p = l
            .get("FORCE_PLATFORM:CHANNEL")
            .ok_or_else(|| e("CHANNEL", "missing".into()))?;
        let chans = l.numbers("FORCE_PLATFORM:CHANNEL").unwrap_or_default();
        let per = chan_p.dims.first().copied().unwrap_or(0);
        if types.len() < used
            || corners.len() < 12 * used
            || origins.len() < 3 * used
            || per < 6
            || chans.len() < per * used
        {
            return Err(e(
                "USED",
                format!(
                    "{used} platforms but TYPE has {}, CORNERS {}, ORIGIN {}, CHANNEL {} values",
                    types.len(),
                    corners.len(),
                    origins.len(),
                    chans.len()
                ),
            ));
        }
        let cal = l.numbers("FORCE_PLATFORM:CAL_MATRIX");
        let cal_dims = l
            .get("FORCE_PLATFORM:CAL_MATRIX")
            .map(|p| p.dims.clone())
            .unwrap_or_default();
        Ok(PlatformParams {
            file,
            types,
            corners,
            origins,
            chans,
            per,
            cal,
            cal_dims,
        })
    }

    /// Platform k (0-based) of TYPE `t` (2 or 4).
    fn platform(
        &self,
        k: usize,
        t: i32,
        analog: &AnalogData,
        ufac: f64,
        length_to_m: f64,
    ) -> Result<ForcePlatform, FormatError> {
        let mut c = [[0.0; 3]; 4];
        for (i, corner) in c.iter_mut().enumerate() {
            for (a, x) in corner.iter_mut().enumerate() {
                *x = self.corners[12 * k + 3 * i + a] * ufac;
            }
        }
        let origin = [
            self.origins[3 * k] * ufac,
            self.origins[3 * k + 1] * ufac,
            self.origins[3 * k + 2] * ufac,
        ];
        let channels = self.channels(k, analog)?;
        let cal_matrix = if t == 4 {
            Some(self.cal_matrix(k)?)
        } else {
            None
        };
        let mu = analog
            .units
            .get(channels[3])
            .map(|s| s.to_ascii_lowercase().replace([' ', '.', '*', '·'], ""))
            .unwrap_or_default();
        let moment_to_nm = match mu.as_str() {
            "nmm" => 1e-3,
            "nm" => 1.0,
            _ => length_to_m,
        };
        Ok(ForcePlatform {
            kind: t as u16,
            corners: c,
            origin,
            channels,
            cal_matrix,
            length_to_m,
            moment_to_nm,
        })
    }

    /// Platform k's six analog channels (0-based indices into `analog.channels`).
    fn channels(&self, k: usize, analog: &AnalogData) -> Result<[usize; 6], FormatError> {
        let mut channels = [0usize; 6];
        for (j, ch) in channels.iter_mut().enumerate() {
            let v = self.chans[self.per * k + j] as i64;
            if v < 1 || v as usize > analog.channels.len() {
                return Err(platform_error(
                    self.file,
                    "CHANNEL",
                    format!(
                        "platform {}: channel {v} is not one of the {} analog channels",
                        k + 1,
                        analog.channels.len()
                    ),
                ));
            }
            *ch = v as usize - 1;
        }
        Ok(channels)
    }

    /// The 6 × 6 calibration matrix of platform k (TYPE 4): identity where `CAL_MATRIX` is
    /// empty, an error where it is missing or too small.
    fn cal_matrix(&self, k: usize) -> Result<[[f64; 6]; 6], FormatError> {
        let cal_dims = &self.cal_dims;
        let stride = cal_dims.first().copied().unwrap_or(0) * cal_dims.get(1).copied().unwrap_or(0);
        match &self.cal {
            Some(v) if v.is_empty() => Ok(identity6()),
            Some(v)
                if cal_dims.len() >= 2
                    && cal_dims[0] >= 6
                    && cal_dims[1] >= 6
                    && v.len() >= stride * (k + 1) =>
            {
                let mut m = [[0.0; 6]; 6];
                let d0 = cal_dims[0];
                for (i, row) in m.iter_mut().enumerate() {
                    for (j, x) in row.iter_mut().enumerate() {
                        // first dimension varies fastest: element (i, j) at i + d0 * j
                        *x = v[stride * k + d0 * j + i];
                    }
                }
                Ok(m)
            }
            _ => Err(platform_error(
                self.file,
                "CAL_MATRIX",
                format!(
                    "platform {} is TYPE 4 but has no 6x6 calibration matrix",
                    k + 1
                ),
            )),
        }
    }
}

fn identity6() -> [[f64; 6]; 6] {
    let mut m = [[0.0; 6]; 6];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    m
}
