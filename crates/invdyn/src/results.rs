//! The results of the inverse dynamics: per joint the reaction force, reaction moment and
//! driving torque (eqs. 25–27), per frame the multipliers λ, the residuals and a status;
//! one frame owned ([`FrameDynamics`]) or borrowed ([`FrameView`]), a whole trial stored
//! flat ([`TrialDynamics`]).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Status of one frame's solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DynStatus {
    /// Solved.
    #[default]
    Solved,
    /// The (constraint + driver) Jacobian is numerically singular in this frame.
    Singular,
    /// The input had NaN or infinite values; outputs are NaN.
    NonFinite,
}

/// Loads of one joint in one frame (global frame, SI units).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize)]
pub struct JointLoads {
    /// Reaction force the parent exerts on the child through the joint, N.
    pub force: [f64; 3],
    /// Reaction moment (from the axis equations) the parent exerts on the child about the
    /// joint centre, N·m (zero for a spherical joint).
    pub moment: [f64; 3],
    /// Driving torque: revolute `[τ, 0, 0]` about the joint axis (right-hand rule);
    /// spherical: the three global components of the driving moment, N·m.
    pub torque: [f64; 3],
}

/// Per-frame residuals: how well the equations of motion and the kinematic constraints hold.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize)]
pub struct FrameResiduals {
    /// max |M q̈ + C_qᵀλ + Gᵀμ − Q_e| (or with B λ_f for the null-space formulation).
    pub equations_of_motion: f64,
    /// max |C(q)|.
    pub position: f64,
    /// max |C_q q̇|.
    pub velocity: f64,
    /// max |C_q q̈ − Q_d|.
    pub acceleration: f64,
}

/// The inverse dynamics of one frame, owned: the output of
/// [`InverseDynamics::frame`](crate::InverseDynamics::frame)
/// (a whole trial's are stored flat in [`TrialDynamics`]).
#[derive(Clone, Debug, Default, Serialize)]
pub struct FrameDynamics {
    /// Per joint, in model order.
    pub joints: Vec<JointLoads>,
    /// The multipliers λ of the constraint rows (model order).
    #[serde(skip)]
    pub lambda: Vec<f64>,
    /// Residuals.
    pub residuals: FrameResiduals,
    /// Status.
    pub status: DynStatus,
}

impl FrameDynamics {
    /// The frame as a [`FrameView`], the form [`TrialDynamics`] hands out.
    pub fn view(&self) -> FrameView<'_> {
        FrameView {
            joints: &self.joints,
            lambda: &self.lambda,
            residuals: self.residuals,
            status: self.status,
        }
    }
}

/// The inverse dynamics of one frame, borrowed from a [`TrialDynamics`] (or from a
/// [`FrameDynamics`], [`FrameDynamics::view`]); the same public fields. Serialises as a
/// [`FrameDynamics`] does (without λ).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct FrameView<'a> {
    /// Per joint, in model order.
    pub joints: &'a [JointLoads],
    /// The multipliers λ of the constraint rows (model order).
    #[serde(skip)]
    pub lambda: &'a [f64],
    /// Residuals.
    pub residuals: FrameResiduals,
    /// Status.
    pub status: DynStatus,
}

/// Where the solver writes one frame: a [`FrameDynamics`]' buffers or one frame of a
/// [`TrialDynamics`]' flat storage. `joints` has one entry per joint of the model, `lambda`
/// one per constraint row.
pub(crate) struct FrameOut<'a> {
    pub(crate) joints: &'a mut [JointLoads],
    pub(crate) lambda: &'a mut [f64],
    pub(crate) residuals: &'a mut FrameResiduals,
    pub(crate) status: &'a mut DynStatus,
}

/// The inverse dynamics of a whole trial, stored flat and frame-major in four arrays
/// allocated once per trial (no allocation per frame). With `nj` joints and `nr`
/// constraint rows per frame ([`TrialDynamics::n_joints`], [`TrialDynamics::n_rows`]) and
/// the strides `sj = nj.max(1)`, `sr = nr.max(1)`:
///
/// - joint loads: frames × `sj` [`JointLoads`], frame k's (model order) at
///   `k * sj..k * sj + nj`;
/// - multipliers λ: frames × `sr` values, frame k's (model order) at `k * sr..k * sr + nr`;
/// - residuals and statuses: one per frame.
///
/// (A stride is 1 where a count is 0, so no frame's slot is empty: one unused entry per
/// frame.) Frames are read as [`FrameView`]s ([`TrialDynamics::frame`],
/// [`TrialDynamics::iter`]). Serialises as `{"frames": [...]}`, each frame as a
/// [`FrameDynamics`] serialises (without λ).
#[derive(Clone, Debug, Default)]
pub struct TrialDynamics {
    /// Joints per frame.
    n_joints: usize,
    /// Constraint rows (multipliers λ) per frame.
    n_rows: usize,
    /// frames × `stride(n_joints)`.
    joints: Vec<JointLoads>,
    /// frames × `stride(n_rows)`.
    lambda: Vec<f64>,
    /// One per frame.
    residuals: Vec<FrameResiduals>,
    /// One per frame.
    status: Vec<DynStatus>,
}

/// The per-frame stride of an array with `n` entries per frame (never 0).
fn stride(n: usize) -> usize {
    n.max(1)
}

impl TrialDynamics {
    /// `frames` frames of `n_joints` joints and `n_rows` multipliers, every value the
    /// default (solved, zero): the one allocation of a trial's output.
    pub(crate) fn new(frames: usize, n_joints: usize, n_rows: usize) -> TrialDynamics {
        TrialDynamics {
            n_joints,
            n_rows,
            joints: vec![JointLoads::default(); frames * stride(n_joints)],
            lambda: vec![0.0; frames * stride(n_rows)],
            residuals: vec![FrameResiduals::default(); frames],
            status: vec![DynStatus::default(); frames],
        }
    }

    /// The frames of `other` appended after this trial's (blocks of one trial solved one
    /// after the other, joined in order). An empty trial takes `other` as it is.
    ///
    /// # Panics
    /// If both hold frames of different models (joints or constraint rows per frame).
    pub fn append(&mut self, other: TrialDynamics) {
        if self.is_empty() {
            *self = other;
            return;
        }
        assert!(
            other.is_empty() || (self.n_joints, self.n_rows) == (other.n_joints, other.n_rows),
            "frames of one model are appended"
        );
        self.joints.extend(other.joints);
        self.lambda.extend(other.lambda);
        self.residuals.extend(other.residuals);
        self.status.extend(other.status);
    }

    /// The statuses and residuals of every frame without the loads and multipliers (each
    /// frame's `joints` and `lambda` empty): what a per-frame record of a trial whose loads
    /// were written elsewhere keeps.
    pub fn without_loads(&self) -> TrialDynamics {
        TrialDynamics {
            n_joints: 0,
            n_rows: 0,
            joints: Vec::new(),
            lambda: Vec::new(),
            residuals: self.residuals.clone(),
            status: self.status.clone(),
        }
    }

    /// Room for `frames` more frames reserved (a trial joined block by block grows once).
    pub fn reserve(&mut self, frames: usize) {
        self.joints.reserve(frames * stride(self.n_joints));
        self.lambda.reserve(frames * stride(self.n_rows));
        self.residuals.reserve(frames);
        self.status.reserve(frames);
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.status.len()
    }

    /// No frames.
    pub fn is_empty(&self) -> bool {
        self.status.is_empty()
    }

    /// Joints per frame (the model's joints).
    pub fn n_joints(&self) -> usize {
        self.n_joints
    }

    /// Multipliers λ per frame (the model's constraint rows).
    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    /// Frame `k`, `None` past the end.
    pub fn frame(&self, k: usize) -> Option<FrameView<'_>> {
        (k < self.len()).then(|| self.view(k))
    }

    /// Frame `k < len()`.
    fn view(&self, k: usize) -> FrameView<'_> {
        let (js, rs) = (stride(self.n_joints), stride(self.n_rows));
        // (a trial without loads, `without_loads`, has empty arrays)
        FrameView {
            joints: self
                .joints
                .get(k * js..k * js + self.n_joints)
                .unwrap_or(&[]),
            lambda: self.lambda.get(k * rs..k * rs + self.n_rows).unwrap_or(&[]),
            residuals: self.residuals[k],
            status: self.status[k],
        }
    }

    /// The frames in order.
    pub fn iter(&self) -> FrameIter<'_> {
        FrameIter {
            trial: self,
            range: 0..self.len(),
        }
    }

    /// The statuses, one per frame.
    pub fn statuses(&self) -> &[DynStatus] {
        &self.status
    }

    /// The residuals, one per frame.
    pub fn residuals(&self) -> &[FrameResiduals] {
        &self.residuals
    }

    /// The storage cut into consecutive batches of `frames_per_batch > 0` frames (the last
    /// may be shorter), in parallel.
    pub(crate) fn par_batches_mut(
        &mut self,
        frames_per_batch: usize,
    ) -> impl IndexedParallelIterator<Item = FramesOut<'_>> + '_ {
        let (n_joints, n_rows) = (self.n_joints, self.n_rows);
        self.joints
            .par_chunks_mut(stride(n_joints) * frames_per_batch)
            .zip(
                self.lambda
                    .par_chunks_mut(stride(n_rows) * frames_per_batch),
            )
            .zip(self.residuals.par_chunks_mut(frames_per_batch))
            .zip(self.status.par_chunks_mut(frames_per_batch))
            .map(move |(((joints, lambda), residuals), status)| FramesOut {
                n_joints,
                n_rows,
                joints,
                lambda,
                residuals,
                status,
            })
    }
}

impl Serialize for TrialDynamics {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        struct Seq<'a>(&'a TrialDynamics);
        impl Serialize for Seq<'_> {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.collect_seq(self.0.iter())
            }
        }
        let mut st = serializer.serialize_struct("TrialDynamics", 1)?;
        st.serialize_field("frames", &Seq(self))?;
        st.end()
    }
}

/// The frames of a [`TrialDynamics`] in order ([`TrialDynamics::iter`]).
#[derive(Clone, Debug)]
pub struct FrameIter<'a> {
    trial: &'a TrialDynamics,
    range: std::ops::Range<usize>,
}

impl<'a> Iterator for FrameIter<'a> {
    type Item = FrameView<'a>;

    fn next(&mut self) -> Option<FrameView<'a>> {
        self.range.next().map(|k| self.trial.view(k))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.range.size_hint()
    }

    fn nth(&mut self, n: usize) -> Option<FrameView<'a>> {
        self.range.nth(n).map(|k| self.trial.view(k))
    }
}

impl DoubleEndedIterator for FrameIter<'_> {
    fn next_back(&mut self) -> Option<Self::Item> {
        self.range.next_back().map(|k| self.trial.view(k))
    }
}

impl ExactSizeIterator for FrameIter<'_> {}

impl std::iter::FusedIterator for FrameIter<'_> {}

impl<'a> IntoIterator for &'a TrialDynamics {
    type Item = FrameView<'a>;
    type IntoIter = FrameIter<'a>;

    fn into_iter(self) -> FrameIter<'a> {
        self.iter()
    }
}

/// Consecutive frames of a [`TrialDynamics`]' storage, written by one thread.
pub(crate) struct FramesOut<'a> {
    n_joints: usize,
    n_rows: usize,
    joints: &'a mut [JointLoads],
    lambda: &'a mut [f64],
    residuals: &'a mut [FrameResiduals],
    status: &'a mut [DynStatus],
}

impl FramesOut<'_> {
    /// Number of frames.
    pub(crate) fn len(&self) -> usize {
        self.status.len()
    }

    /// Frame `k < len()` of the batch.
    pub(crate) fn frame(&mut self, k: usize) -> FrameOut<'_> {
        let (js, rs) = (stride(self.n_joints), stride(self.n_rows));
        FrameOut {
            joints: &mut self.joints[k * js..k * js + self.n_joints],
            lambda: &mut self.lambda[k * rs..k * rs + self.n_rows],
            residuals: &mut self.residuals[k],
            status: &mut self.status[k],
        }
    }
}
