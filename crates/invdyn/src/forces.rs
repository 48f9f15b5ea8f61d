//! External loads: OpenSim-style force series and their resampling to the kinematics' time
//! base.

/// A load applied in one frame: a force at a global point, and a free moment, on a body.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AppliedLoad {
    /// Body index.
    pub body: usize,
    /// Force, N, global frame.
    pub force: [f64; 3],
    /// Point of application, m, global frame.
    pub point: [f64; 3],
    /// Free moment, N·m, global frame.
    pub torque: [f64; 3],
}

/// A sampled external force in OpenSim's external-loads convention (`<name>_vx _vy _vz`,
/// `<name>_px _py _pz`, optional `<name>_torque_x _y _z`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ExternalForceSeries {
    /// Name (column prefix), mapped to a body by the model file.
    pub name: String,
    /// Body index.
    pub body: usize,
    /// Sample times, s, strictly increasing.
    pub time: Vec<f64>,
    /// Force per sample, N.
    pub force: Vec<[f64; 3]>,
    /// Point of application per sample, m.
    pub point: Vec<[f64; 3]>,
    /// Free moment per sample, N·m (empty: none).
    pub torque: Vec<[f64; 3]>,
}

impl ExternalForceSeries {
    /// The load at time t by linear interpolation between the two neighbouring samples
    /// (documented in docs/METHOD.md §5): exact at the samples, no overshoot; outside the
    /// series' time span the force is zero (no extrapolation of a force plate). A sample
    /// with a NaN point (an unloaded plate's masked centre of pressure) counts as no force.
    pub fn at(&self, t: f64) -> Option<AppliedLoad> {
        let n = self.time.len();
        if n == 0 || !t.is_finite() {
            return None;
        }
        let eps = 1e-9 * (self.time[n - 1] - self.time[0]).abs().max(1e-9);
        if t < self.time[0] - eps || t > self.time[n - 1] + eps {
            return None;
        }
        let k = match self.time.partition_point(|&x| x <= t) {
            0 => 0,
            k if k >= n => n - 1,
            k => k - 1,
        };
        let (k1, w) = if k + 1 < n {
            let dt = self.time[k + 1] - self.time[k];
            (
                k + 1,
                if dt > 0.0 {
                    ((t - self.time[k]) / dt).clamp(0.0, 1.0)
                } else {
                    0.0
                },
            )
        } else {
            (k, 0.0)
        };
        let lerp = |v: &[[f64; 3]]| -> [f64; 3] {
            if v.is_empty() {
                return [0.0; 3];
            }
            let (a, b) = (v[k], v[k1]);
            [
                a[0] + w * (b[0] - a[0]),
                a[1] + w * (b[1] - a[1]),
                a[2] + w * (b[2] - a[2]),
            ]
        };
        let point = lerp(&self.point);
        let force = lerp(&self.force);
        let torque = lerp(&self.torque);
        if point.iter().any(|x| !x.is_finite()) {
            // masked centre of pressure: no contact
            return None;
        }
        Some(AppliedLoad {
            body: self.body,
            force,
            point,
            torque: if torque.iter().all(|x| x.is_finite()) {
                torque
            } else {
                [0.0; 3]
            },
        })
    }

    /// Resamples a set of series to the given times: `loads[k]` lists the loads of frame k
    /// (the frames in parallel).
    pub fn resample(series: &[ExternalForceSeries], times: &[f64]) -> Vec<Vec<AppliedLoad>> {
        use rayon::prelude::*;
        times
            .par_iter()
            .with_min_len(256)
            .map(|&t| series.iter().filter_map(|s| s.at(t)).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_linearly_and_is_zero_outside() {
        let s = ExternalForceSeries {
            name: "f".into(),
            body: 0,
            time: vec![0.0, 1.0, 2.0],
            force: vec![[0.0, 0.0, 0.0], [2.0, 4.0, 6.0], [0.0, 0.0, 0.0]],
            point: vec![[1.0; 3]; 3],
            torque: vec![],
        };
        let l = s.at(0.25).expect("inside");
        assert_eq!(l.force, [0.5, 1.0, 1.5]);
        assert_eq!(s.at(1.0).expect("sample").force, [2.0, 4.0, 6.0]);
        assert!(s.at(2.5).is_none());
        assert!(s.at(-0.1).is_none());
    }
}
