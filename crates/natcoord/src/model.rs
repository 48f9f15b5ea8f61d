//! The immutable [`Model`]: bodies, joints, markers, forces and the constraint list built
//! from a [`ModelFile`].

use crate::body::{self, Body, NB};
use crate::build::{self, Site};
use crate::constraints::JacobianPattern;
use crate::error::ModelError;
use crate::expr::ScalarProduct;
use crate::file::ModelFile;
use nalgebra::Matrix4;
use std::path::Path;

/// Where a constraint row comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// One of the six rigid-body equations of a body (eq. 6).
    RigidBody {
        /// Body index.
        body: usize,
        /// Which: 0 |r_j − r_i|², 1 u·u, 2 v·v, 3 (r_j − r_i)·u, 4 (r_j − r_i)·v, 5 u·v.
        which: usize,
    },
    /// A coincident-point equation of a joint, component `axis` (0 x, 1 y, 2 z) (eq. 7).
    JointPoint {
        /// Joint index.
        joint: usize,
        /// Component.
        axis: usize,
    },
    /// An axis equation of a joint (eq. 8): a revolute axis at a constant scalar product
    /// with a vector of the other body (`which` 0 or 1), or a universal joint's two axes at
    /// their reference angle (`which` 0).
    JointAxis {
        /// Joint index.
        joint: usize,
        /// Which equation of the joint.
        which: usize,
    },
    /// A user-given scalar-product constraint.
    User {
        /// Index in the model file's `constraints`.
        index: usize,
    },
}

/// One scalar constraint row: its scalar product, its origin and a label.
#[derive(Clone, Debug)]
pub struct Constraint {
    /// C = a·b − c.
    pub sp: ScalarProduct,
    /// Where it comes from.
    pub origin: Origin,
    /// Human-readable label, e.g. `B2 |rj-ri|^2` or `J3 point x`.
    pub label: String,
}

pub use crate::joint::Joint;

/// A marker attached to one or two bodies with constant local coordinates.
#[derive(Clone, Debug)]
pub struct Marker {
    /// Name.
    pub name: String,
    /// (body index, local coordinates c) for each body it belongs to.
    pub attachments: Vec<(usize, [f64; 3])>,
    /// False for a marker whose local coordinates the model file does not give: they are
    /// NaN until estimated from a trial ([`Model::with_estimated_markers`]).
    pub placed: bool,
    /// The weight w_k of the marker in the fit (eq. 19w; 1 unless the model file says).
    pub weight: f64,
}

/// An external force name mapped to a body.
#[derive(Clone, Debug)]
pub struct ForceApplication {
    /// Name (MOT column prefix).
    pub name: String,
    /// Body index.
    pub body: usize,
}

/// An immutable natural-coordinate model: made only by its constructors and derivations
/// (each returns a new model with its caches derived afresh) and read through accessors.
/// `Clone + Send + Sync`: share it across threads and keep per-thread buffers in a workspace
/// of the solver crates (Pinocchio's Model/Data split).
#[derive(Clone, Debug)]
pub struct Model {
    name: String,
    /// Gravity, m/s².
    gravity: [f64; 3],
    /// Body b owns coordinates 12b .. 12b + 12.
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    markers: Vec<Marker>,
    forces: Vec<ForceApplication>,
    constraints: Vec<Constraint>,
    // derived from the above when the model is made
    mass4: Vec<Matrix4<f64>>,
    com_local: Vec<[f64; 3]>,
    pattern: JacobianPattern,
    n_drivers: usize,
}

/// Largest model file [`Model::from_file`] reads: 64 MiB (the same as
/// `formats::MAX_DOC_FILE_BYTES`; the largest model is a few hundred KiB). A larger file, or a
/// device that gives more (`/dev/zero`), is refused before it fills the memory.
pub const MAX_MODEL_FILE_BYTES: u64 = 64 << 20;

/// The text of `path`, at most `limit` bytes: a regular file's size is checked from its
/// metadata, any other file is read through a bounded reader (an error of kind
/// `FileTooLarge` beyond the limit; `InvalidData` for non-UTF-8 text).
pub fn read_limited_text(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    let too_large = |what: String| {
        std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!(
                "{what}, more than the {} MiB this reader accepts; not read",
                limit >> 20
            ),
        )
    };
    if meta.is_file() && meta.len() > limit {
        return Err(too_large(format!("the file is {} bytes", meta.len())));
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large("the file gives more bytes".to_string()));
    }
    String::from_utf8(bytes)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.utf8_error()))
}

impl Model {
    /// Reads and validates a model file (at most [`MAX_MODEL_FILE_BYTES`]).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text =
            read_limited_text(path, MAX_MODEL_FILE_BYTES).map_err(|source| ModelError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Self::from_json_str(&text, &path.display().to_string())
    }

    /// Parses and validates a model from JSON text; `source` names it in errors.
    pub fn from_json_str(text: &str, source: &str) -> Result<Model, ModelError> {
        let file: ModelFile = serde_json::from_str(text).map_err(|e| ModelError::Json {
            file: source.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        Self::build(&file, source, Some(text))
    }

    /// Builds a model from an in-memory model file.
    pub fn from_model_file(file: &ModelFile) -> Result<Model, ModelError> {
        Self::build(file, "<model>", None)
    }

    /// Builds a model: each part validated in turn (crate::build), then the caches derived
    /// from them (mass blocks, centres of mass, the Jacobian pattern), sealed in the model.
    fn build(file: &ModelFile, source: &str, text: Option<&str>) -> Result<Model, ModelError> {
        let site = Site { source, text };
        let bodies = build::bodies(file, site)?;
        let qref = build::global_ref(&bodies);
        let mut constraints = build::rigid_body_rows(&bodies, &qref);
        let joints = build::joints(file, site, &bodies, &qref, &mut constraints)?;
        build::user_rows(file, site, &bodies, &qref, &mut constraints)?;
        let markers = build::markers(file, site, &bodies)?;
        let forces = build::forces(file, site, &bodies)?;
        let (mass4, com_local) = build::mass_data(&bodies, site)?;
        let pattern = JacobianPattern::from_constraints(&constraints, NB * bodies.len());
        let n_drivers = joints.iter().map(|j| j.n_drivers).sum();
        Ok(Model {
            name: file.name.clone(),
            gravity: file.gravity,
            bodies,
            joints,
            markers,
            forces,
            constraints,
            mass4,
            com_local,
            pattern,
            n_drivers,
        })
    }

    /// The model's name.
    #[inline]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Gravity, m/s², global frame.
    #[inline]
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity
    }

    /// The bodies; body b owns coordinates 12b .. 12b + 12.
    #[inline]
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The joints, in model-file order.
    #[inline]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The markers, in model-file order.
    #[inline]
    pub fn markers(&self) -> &[Marker] {
        &self.markers
    }

    /// The external forces, in model-file order.
    #[inline]
    pub fn forces(&self) -> &[ForceApplication] {
        &self.forces
    }

    /// The constraint rows: per body its six rigid-body rows (eq. 6), then per joint its
    /// point and axis rows (eqs. 7–8), then the user scalar products.
    #[inline]
    pub fn constraints(&self) -> &[Constraint] {
        &self.constraints
    }

    /// Number of natural coordinates, 12 × bodies.
    pub fn n_coords(&self) -> usize {
        NB * self.bodies.len()
    }

    /// Number of constraint rows.
    pub fn n_constraints(&self) -> usize {
        self.constraints.len()
    }

    /// Number of driver rows (one per rotational degree of freedom of the joints).
    pub fn n_drivers(&self) -> usize {
        self.n_drivers
    }

    /// The reference configuration of the whole model.
    pub fn reference_q(&self) -> Vec<f64> {
        build::global_ref(&self.bodies)
    }

    /// The 4×4 matrices M̄_b of the bodies (M_b = M̄_b ⊗ I₃, eq. 10).
    pub fn mass_blocks(&self) -> &[Matrix4<f64>] {
        &self.mass4
    }

    /// Local coordinates of each body's centre of mass.
    pub fn com_local(&self) -> &[[f64; 3]] {
        &self.com_local
    }

    /// The sparsity pattern of C_q.
    pub fn pattern(&self) -> &JacobianPattern {
        &self.pattern
    }

    /// Body index by name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Joint index by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Marker index by name.
    pub fn marker_index(&self, name: &str) -> Option<usize> {
        self.markers.iter().position(|m| m.name == name)
    }

    /// The dense mass matrix M (n × n, row-major), overwritten into `out`.
    pub fn mass_matrix_dense(&self, out: &mut [f64]) {
        let n = self.n_coords();
        out[..n * n].fill(0.0);
        for (b, m4) in self.mass4.iter().enumerate() {
            let o = NB * b;
            for a in 0..4 {
                for c in 0..4 {
                    for d in 0..3 {
                        out[(o + 3 * a + d) * n + o + 3 * c + d] = m4[(a, c)];
                    }
                }
            }
        }
    }

    /// y = M x (block-diagonal product, eq. 10), overwriting `y`.
    pub fn mass_mul(&self, x: &[f64], y: &mut [f64]) {
        for (b, m4) in self.mass4.iter().enumerate() {
            let o = NB * b;
            for a in 0..4 {
                for d in 0..3 {
                    let mut s = 0.0;
                    for c in 0..4 {
                        s += m4[(a, c)] * x[o + 3 * c + d];
                    }
                    y[o + 3 * a + d] = s;
                }
            }
        }
    }

    /// Adds the generalised gravity force Q_g = Σ_b n(c̄_b) ⊗ m_b g (eq. 13) into `out`.
    pub fn add_gravity(&self, out: &mut [f64]) {
        for (b, body) in self.bodies.iter().enumerate() {
            let m = body.inertia.mass;
            let f = [
                m * self.gravity[0],
                m * self.gravity[1],
                m * self.gravity[2],
            ];
            body::add_point_force(&self.com_local[b], &f, &mut out[NB * b..NB * b + NB]);
        }
    }

    /// Adds the generalised force of a force `f` (N, global) applied at the global point `p`
    /// on body `b`, re-expressed in the body basis of the configuration q (eq. 14).
    /// Returns false when the body basis is singular in q.
    pub fn add_point_force(
        &self,
        q: &[f64],
        b: usize,
        p: &[f64; 3],
        f: &[f64; 3],
        out: &mut [f64],
    ) -> bool {
        let qb = &q[NB * b..NB * b + NB];
        match body::local_coords(qb, p) {
            Some(c) => {
                body::add_point_force(&c, f, &mut out[NB * b..NB * b + NB]);
                true
            }
            None => false,
        }
    }

    /// Adds the generalised force of a free moment `t` (N·m, global) on body `b` (eq. 15).
    pub fn add_couple(&self, q: &[f64], b: usize, t: &[f64; 3], out: &mut [f64]) -> bool {
        let qb = &q[NB * b..NB * b + NB];
        let mut g = [0.0; 12];
        let ok = body::couple_generalised_force(qb, t, &mut g);
        for (o, gi) in out[NB * b..NB * b + NB].iter_mut().zip(g) {
            *o += gi;
        }
        ok
    }

    /// The anatomical frame [x̂ ŷ ẑ] of body `b` in configuration q (`None` when the model
    /// gives the body no frame, or its basis is degenerate in q).
    pub fn anatomical_frame(&self, b: usize, q: &[f64]) -> Option<nalgebra::Matrix3<f64>> {
        let body = &self.bodies[b];
        crate::body::anatomical_frame(&q[body.offset..body.offset + NB], body.anatomical.as_ref()?)
    }

    /// The angular velocity ω of body `b`'s anatomical frame (global components, rad/s).
    pub fn anatomical_rate(
        &self,
        b: usize,
        q: &[f64],
        qd: &[f64],
    ) -> Option<nalgebra::Vector3<f64>> {
        let body = &self.bodies[b];
        let r = body.offset..body.offset + NB;
        crate::body::anatomical_rate(&q[r.clone()], &qd[r], body.anatomical.as_ref()?)
    }

    /// [`Model::anatomical_rate`] with body `b`'s frame `f` in q already known.
    pub fn anatomical_rate_of(
        &self,
        b: usize,
        f: &nalgebra::Matrix3<f64>,
        qd: &[f64],
    ) -> Option<nalgebra::Vector3<f64>> {
        let body = &self.bodies[b];
        let r = body.offset..body.offset + NB;
        Some(crate::body::anatomical_rate_of(
            f,
            &qd[r],
            body.anatomical.as_ref()?,
        ))
    }

    /// The names of the bodies no chain of joints joins to the ground (in model order;
    /// empty when every body is on one). Inverse dynamics needs every body on such a chain
    /// (a floating base through a `free` joint): the loads of a body joined to nothing are
    /// undetermined.
    pub fn bodies_off_ground(&self) -> Vec<&str> {
        let mut reached = vec![false; self.bodies.len()];
        let mut changed = true;
        while changed {
            changed = false;
            for j in &self.joints {
                let parent_in = j.parent.is_none_or(|p| reached[p]);
                if parent_in && !reached[j.child] {
                    reached[j.child] = true;
                    changed = true;
                }
                // a joint written child → parent still joins the two
                if let Some(p) = j.parent {
                    if reached[j.child] && !reached[p] {
                        reached[p] = true;
                        changed = true;
                    }
                }
            }
        }
        self.bodies
            .iter()
            .zip(&reached)
            .filter(|(_, r)| !**r)
            .map(|(b, _)| b.name.as_str())
            .collect()
    }

    /// The unit axes of joint `j`'s driver couples in q, in driver order: revolute (ŵ),
    /// universal (â_parent, â_child); empty for spherical and free joints (their couples
    /// are about the global x, y, z). `None` when an axis vanishes in q.
    pub fn driver_axes(&self, j: usize, q: &[f64]) -> Option<Vec<[f64; 3]>> {
        self.joints[j]
            .axes
            .iter()
            .map(|a| crate::joint::unit_axis(a, q))
            .collect()
    }

    /// The joint axis unit vector ŵ(q) of a revolute joint (`None` for the other kinds).
    pub fn joint_axis(&self, j: usize, q: &[f64]) -> Option<[f64; 3]> {
        crate::joint::unit_axis(self.joints[j].axis.as_ref()?, q)
    }

    /// Driver rows G (n_drivers × n, row-major, overwritten): for each degree of freedom of
    /// each joint, the generalised force of a unit couple about its axis — revolute ŵ,
    /// universal â_parent and â_child, spherical and free the global x, y, z — exerted by the
    /// parent on the child and the opposite on the parent (eq. 17), and for a free joint first
    /// the unit forces along x, y, z at the joint point. With M q̈ + C_qᵀλ + Gᵀμ = Q_e, the
    /// driving torque is τ = −μ. False when a body basis or an axis is singular in q.
    pub fn driver_rows(&self, q: &[f64], out: &mut [f64]) -> bool {
        let n = self.n_coords();
        out[..self.n_drivers * n].fill(0.0);
        let mut ok = true;
        for joint in &self.joints {
            let rows =
                &mut out[joint.driver_offset * n..(joint.driver_offset + joint.n_drivers) * n];
            ok &= crate::joint::driver_rows(joint, q, n, rows);
        }
        ok
    }

    /// Positions of all markers for configuration q (a marker on two bodies: the mean of
    /// the two predictions, identical on the manifold) (eq. 18).
    pub fn marker_positions(&self, q: &[f64], out: &mut [[f64; 3]]) {
        for (m, mk) in self.markers.iter().enumerate() {
            let mut s = [0.0; 3];
            for (b, c) in &mk.attachments {
                let p = body::point(&q[NB * b..NB * b + NB], c);
                for d in 0..3 {
                    s[d] += p[d];
                }
            }
            let k = mk.attachments.len() as f64;
            out[m] = [s[0] / k, s[1] / k, s[2] / k];
        }
    }

    /// True when some marker has no local coordinates yet.
    pub fn has_unplaced_markers(&self) -> bool {
        self.markers.iter().any(|m| !m.placed)
    }

    /// Places the markers the model file leaves unplaced from a trial (eq. 19b): the body
    /// coordinates of each frame are fitted to the placed markers (eq. 19), and an unplaced
    /// marker's local coordinates are the mean over frames of X(q_b)⁻¹(m − r_i). `markers` is
    /// frames × model markers (m, NaN = missing). Returns the placed model and, per estimated
    /// marker, its name, local coordinates and the number of frames used; a marker seen in no
    /// usable frame stays unplaced (its positions NaN) and is listed with 0 frames.
    pub fn with_estimated_markers(
        &self,
        markers: &[[f64; 3]],
    ) -> (Model, Vec<(String, [f64; 3], usize)>) {
        let nm = self.markers.len();
        let n = self.n_coords();
        let map = crate::markers::MarkerMap::new(self);
        let frames = markers.len().checked_div(nm).unwrap_or(0);
        // body coordinates of every frame from the placed markers (eq. 19)
        let mut q = vec![0.0; frames * n];
        let mut fits = vec![crate::markers::BodyFit::Missing; self.bodies.len()];
        for k in 0..frames {
            map.measured_coordinates(
                self,
                &markers[k * nm..(k + 1) * nm],
                &mut q[k * n..(k + 1) * n],
                &mut fits,
            );
        }
        let mut out = self.clone();
        let mut report = Vec::new();
        for (m, mk) in out.markers.iter_mut().enumerate() {
            if mk.placed {
                continue;
            }
            let (b, _) = mk.attachments[0];
            let body_q = (0..frames).map(|k| {
                let mut qb = [0.0; NB];
                qb.copy_from_slice(&q[k * n + NB * b..k * n + NB * (b + 1)]);
                qb
            });
            let positions = (0..frames).map(|k| markers[k * nm + m]);
            match crate::markers::estimate_marker_local(body_q, positions) {
                Some((c, used)) => {
                    mk.attachments[0].1 = c;
                    mk.placed = true;
                    report.push((mk.name.clone(), c, used));
                }
                None => report.push((mk.name.clone(), [f64::NAN; 3], 0)),
            }
        }
        (out, report)
    }

    /// A copy with other constraint constants (same order as `constraints`).
    pub fn with_parameters(&self, c: &[f64]) -> Model {
        let mut m = self.clone();
        for (con, &v) in m.constraints.iter_mut().zip(c) {
            con.sp.c = v;
        }
        m
    }

    /// The constraint constants c.
    pub fn parameters(&self) -> Vec<f64> {
        self.constraints.iter().map(|c| c.sp.c).collect()
    }
}
