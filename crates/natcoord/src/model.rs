//! The immutable [`Model`]: bodies, joints, markers, forces and the constraint list built
//! from a [`ModelFile`](crate::file::ModelFile).

use crate::body::{self, Body, Inertia, NB, RI, RJ, U, V};
use crate::error::ModelError;
use crate::expr::{cross, dot, norm, NormRef, ParamKind, ScalarProduct, Vec3Expr};
use crate::file::{JointKind, ModelFile};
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
    /// An axis equation of a revolute joint: the axis at a constant scalar product with a
    /// vector of the other body (eq. 8).
    JointAxis {
        /// Joint index.
        joint: usize,
        /// 0 or 1.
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

/// A joint of the model.
#[derive(Clone, Debug)]
pub struct Joint {
    /// Name.
    pub name: String,
    /// Kind.
    pub kind: JointKind,
    /// Parent body index, `None` for ground.
    pub parent: Option<usize>,
    /// Child body index.
    pub child: usize,
    /// The joint point as a vector expression on the parent (a constant for ground).
    pub point_parent: Vec3Expr,
    /// The joint point as a vector expression on the child.
    pub point_child: Vec3Expr,
    /// Revolute: the axis vector (on parent, child or ground).
    pub axis: Option<Vec3Expr>,
    /// Constraint rows of the point coincidence (x, y, z); empty for a free joint.
    pub point_rows: Vec<usize>,
    /// Constraint rows of the axis equations (revolute only).
    pub axis_rows: Vec<usize>,
    /// Number of driver rows (rotational degrees of freedom): 1 revolute, 3 spherical.
    pub n_drivers: usize,
    /// Index of the joint's first driver row among all drivers.
    pub driver_offset: usize,
}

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
}

/// An external force name mapped to a body.
#[derive(Clone, Debug)]
pub struct ForceApplication {
    /// Name (MOT column prefix).
    pub name: String,
    /// Body index.
    pub body: usize,
}

/// An immutable natural-coordinate model. `Send + Sync`: share it across threads and keep
/// per-thread buffers in a workspace of the solver crates (Pinocchio's Model/Data split).
#[derive(Clone, Debug)]
pub struct Model {
    /// Name.
    pub name: String,
    /// Gravity, m/s².
    pub gravity: [f64; 3],
    /// Bodies; body b owns coordinates 12b .. 12b + 12.
    pub bodies: Vec<Body>,
    /// Joints.
    pub joints: Vec<Joint>,
    /// Markers.
    pub markers: Vec<Marker>,
    /// External forces.
    pub forces: Vec<ForceApplication>,
    /// The constraint rows.
    pub constraints: Vec<Constraint>,
    mass4: Vec<Matrix4<f64>>,
    com_local: Vec<[f64; 3]>,
    pattern: crate::constraints::JacobianPattern,
    n_drivers: usize,
}

fn vector_expr(body: &Body, name: &str) -> Option<(Vec3Expr, NormRef, usize)> {
    let o = body.offset;
    match name {
        "u" => Some((Vec3Expr::block(o + U), NormRef::Unit, U)),
        "v" => Some((Vec3Expr::block(o + V), NormRef::Unit, V)),
        "rj-ri" => {
            let mut e = Vec3Expr::block(o + RJ);
            e.push(o + RI, -1.0);
            Some((e, NormRef::BodyLength(usize::MAX), RJ))
        }
        _ => None,
    }
}

/// Find the 1-based line of the n-th occurrence of `"key": "value"` style text (best effort).
fn locate(text: Option<&str>, needle: &str) -> Option<usize> {
    let text = text?;
    let pos = text.find(needle)?;
    Some(text[..pos].matches('\n').count() + 1)
}

impl Model {
    /// Reads and validates a model file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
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

    fn build(file: &ModelFile, source: &str, text: Option<&str>) -> Result<Model, ModelError> {
        let invalid = |path: String, needle: Option<String>, message: String| ModelError::Invalid {
            file: source.to_string(),
            line: needle.and_then(|n| locate(text, &n)),
            path,
            message,
        };
        if file.bodies.is_empty() {
            return Err(invalid(
                "bodies".into(),
                None,
                "the model has no body".into(),
            ));
        }
        // ---- bodies
        let mut bodies = Vec::with_capacity(file.bodies.len());
        for (b, bf) in file.bodies.iter().enumerate() {
            let p = format!("bodies[{b}]");
            let name_needle = Some(format!("\"{}\"", bf.name));
            if bf.name.is_empty() || bf.name == "ground" {
                return Err(invalid(
                    format!("{p}.name"),
                    name_needle,
                    format!("invalid body name {:?}", bf.name),
                ));
            }
            if bodies.iter().any(|x: &Body| x.name == bf.name) {
                return Err(invalid(
                    format!("{p}.name"),
                    name_needle,
                    format!("duplicate body name {:?}", bf.name),
                ));
            }
            let all = [bf.ri, bf.rj, bf.u, bf.v, bf.com.unwrap_or([0.0; 3])];
            if all.iter().flatten().any(|x| !x.is_finite())
                || !bf.mass.is_finite()
                || bf.inertia.iter().flatten().any(|x| !x.is_finite())
            {
                return Err(invalid(p, name_needle, "non-finite number".into()));
            }
            if bf.mass <= 0.0 {
                return Err(invalid(
                    format!("{p}.mass"),
                    name_needle,
                    format!("mass must be positive (got {})", bf.mass),
                ));
            }
            for (nm, vec) in [("u", bf.u), ("v", bf.v)] {
                if (norm(&vec) - 1.0).abs() > 1e-6 {
                    return Err(invalid(
                        format!("{p}.{nm}"),
                        name_needle,
                        format!("{nm} must be a unit vector (|{nm}| = {})", norm(&vec)),
                    ));
                }
            }
            let mut reference = [0.0; 12];
            reference[RI..RI + 3].copy_from_slice(&bf.ri);
            reference[RJ..RJ + 3].copy_from_slice(&bf.rj);
            reference[U..U + 3].copy_from_slice(&bf.u);
            reference[V..V + 3].copy_from_slice(&bf.v);
            let com = bf.com.unwrap_or([
                0.5 * (bf.ri[0] + bf.rj[0]),
                0.5 * (bf.ri[1] + bf.rj[1]),
                0.5 * (bf.ri[2] + bf.rj[2]),
            ]);
            let body = Body {
                name: bf.name.clone(),
                reference,
                inertia: Inertia {
                    mass: bf.mass,
                    com,
                    inertia: bf.inertia,
                },
                offset: NB * b,
            };
            let x = body::basis(&body.reference);
            if x.determinant().abs() < 1e-9 * body.reference_length().max(1e-12) {
                return Err(invalid(
                    p,
                    name_needle,
                    "degenerate body basis: r_j − r_i, u and v must not be coplanar".into(),
                ));
            }
            bodies.push(body);
        }
        let body_index = |name: &str| bodies.iter().position(|b| b.name == name);

        // ---- rigid-body constraints (eq. 6)
        let mut constraints = Vec::new();
        let qref = global_ref(&bodies);
        for (b, body) in bodies.iter().enumerate() {
            let o = body.offset;
            let mut d = Vec3Expr::block(o + RJ);
            d.push(o + RI, -1.0);
            let u = Vec3Expr::block(o + U);
            let v = Vec3Expr::block(o + V);
            let len = NormRef::BodyLength(b);
            let rows: [(Vec3Expr, Vec3Expr, ParamKind, &str); 6] = [
                (d, d, ParamKind::SquaredLength, "|rj-ri|^2"),
                (u, u, ParamKind::Fixed, "u.u"),
                (v, v, ParamKind::Fixed, "v.v"),
                (
                    d,
                    u,
                    ParamKind::Angle {
                        a_norm: len,
                        b_norm: NormRef::Unit,
                    },
                    "(rj-ri).u",
                ),
                (
                    d,
                    v,
                    ParamKind::Angle {
                        a_norm: len,
                        b_norm: NormRef::Unit,
                    },
                    "(rj-ri).v",
                ),
                (
                    u,
                    v,
                    ParamKind::Angle {
                        a_norm: NormRef::Unit,
                        b_norm: NormRef::Unit,
                    },
                    "u.v",
                ),
            ];
            for (which, (a, bb, kind, lab)) in rows.into_iter().enumerate() {
                let mut sp = ScalarProduct {
                    a,
                    b: bb,
                    c: 0.0,
                    kind,
                };
                sp.c = if which == 1 || which == 2 {
                    1.0
                } else {
                    // Value in the reference configuration (the model-file parameters).
                    sp.product(&qref)
                };
                constraints.push(Constraint {
                    sp,
                    origin: Origin::RigidBody { body: b, which },
                    label: format!("{} {lab}", body.name),
                });
            }
        }

        // ---- joints (eq. 7–8)
        let mut joints = Vec::new();
        let mut n_drivers = 0;
        for (j, jf) in file.joints.iter().enumerate() {
            let p = format!("joints[{j}]");
            let needle = Some(format!("\"{}\"", jf.name));
            if joints.iter().any(|x: &Joint| x.name == jf.name) {
                return Err(invalid(
                    format!("{p}.name"),
                    needle,
                    format!("duplicate joint name {:?}", jf.name),
                ));
            }
            let parent = if jf.parent == "ground" {
                None
            } else {
                Some(body_index(&jf.parent).ok_or_else(|| {
                    invalid(
                        format!("{p}.parent"),
                        needle.clone(),
                        format!("unknown body {:?}", jf.parent),
                    )
                })?)
            };
            let child = body_index(&jf.child).ok_or_else(|| {
                invalid(
                    format!("{p}.child"),
                    needle.clone(),
                    format!("unknown body {:?}", jf.child),
                )
            })?;
            if parent == Some(child) {
                return Err(invalid(
                    p,
                    needle,
                    "parent and child are the same body".into(),
                ));
            }
            let point_on = |b: Option<usize>| -> Result<Vec3Expr, ModelError> {
                match b {
                    None => Ok(Vec3Expr::constant(jf.point)),
                    Some(b) => point_expr(&bodies[b], &jf.point).ok_or_else(|| {
                        invalid(
                            format!("{p}.point"),
                            needle.clone(),
                            "cannot express the joint point on the body".into(),
                        )
                    }),
                }
            };
            let pp = point_on(parent)?;
            let pc = point_on(Some(child))?;
            let diff = pp.add_scaled(&pc, -1.0);
            if jf.kind == JointKind::Free && parent.is_some() {
                return Err(invalid(
                    format!("{p}.parent"),
                    needle,
                    "a free joint connects a body to `ground`".into(),
                ));
            }
            let n_point = if jf.kind == JointKind::Free { 0 } else { 3 };
            let mut point_rows = Vec::with_capacity(n_point);
            for d in 0..n_point {
                let mut e = [0.0; 3];
                e[d] = 1.0;
                point_rows.push(constraints.len());
                constraints.push(Constraint {
                    sp: ScalarProduct {
                        a: Vec3Expr::constant(e),
                        b: diff,
                        c: 0.0,
                        kind: ParamKind::Fixed,
                    },
                    origin: Origin::JointPoint { joint: j, axis: d },
                    label: format!("{} point {}", jf.name, ["x", "y", "z"][d]),
                });
            }
            let mut axis = None;
            let mut axis_rows = Vec::new();
            let n_dr = match jf.kind {
                JointKind::Free => {
                    if jf.axis.is_some() {
                        return Err(invalid(
                            format!("{p}.axis"),
                            needle,
                            "a free joint has no axis".into(),
                        ));
                    }
                    6
                }
                JointKind::Spherical => {
                    if jf.axis.is_some() {
                        return Err(invalid(
                            format!("{p}.axis"),
                            needle,
                            "a spherical joint has no axis".into(),
                        ));
                    }
                    3
                }
                JointKind::Revolute => {
                    let af = jf.axis.as_ref().ok_or_else(|| {
                        invalid(
                            format!("{p}.axis"),
                            needle.clone(),
                            "a revolute joint needs an axis".into(),
                        )
                    })?;
                    // The axis vector w and its norm reference; and the other side's vectors.
                    let (w, w_norm, on_parent) = if af.body == "ground" {
                        let dir = af.direction.ok_or_else(|| {
                            invalid(
                                format!("{p}.axis.direction"),
                                needle.clone(),
                                "a ground axis needs a direction".into(),
                            )
                        })?;
                        let n = norm(&dir);
                        if n < 1e-9 || parent.is_some() {
                            return Err(invalid(
                                format!("{p}.axis"),
                                needle,
                                "degenerate axis, or ground axis on a joint without ground parent"
                                    .into(),
                            ));
                        }
                        let dir = [dir[0] / n, dir[1] / n, dir[2] / n];
                        (Vec3Expr::constant(dir), NormRef::Unit, true)
                    } else {
                        let b = body_index(&af.body).ok_or_else(|| {
                            invalid(
                                format!("{p}.axis.body"),
                                needle.clone(),
                                format!("unknown body {:?}", af.body),
                            )
                        })?;
                        if Some(b) != parent && b != child {
                            return Err(invalid(
                                format!("{p}.axis.body"),
                                needle,
                                "the axis must belong to the parent or the child".into(),
                            ));
                        }
                        let vname = af.vector.as_deref().unwrap_or("");
                        let (e, nr, _) = vector_expr(&bodies[b], vname).ok_or_else(|| {
                            invalid(
                                format!("{p}.axis.vector"),
                                needle.clone(),
                                format!("unknown vector {vname:?} (use u, v or rj-ri)"),
                            )
                        })?;
                        let nr = match nr {
                            NormRef::BodyLength(_) => NormRef::BodyLength(b),
                            x => x,
                        };
                        (e, nr, Some(b) == parent)
                    };
                    let w0 = w.eval(&qref);
                    if norm(&w0) < 1e-9 {
                        return Err(invalid(
                            format!("{p}.axis"),
                            needle,
                            "degenerate axis (zero length)".into(),
                        ));
                    }
                    let other = if on_parent { Some(child) } else { parent };
                    let cands = candidate_vectors(&bodies, other);
                    let (i1, i2) = best_pair(&w0, &cands, &qref);
                    for (which, idx) in [i1, i2].into_iter().enumerate() {
                        let (ref a, a_norm) = cands[idx];
                        let sp = ScalarProduct {
                            a: w,
                            b: *a,
                            c: dot(&w0, &a.eval(&qref)),
                            kind: ParamKind::Angle {
                                a_norm: w_norm,
                                b_norm: a_norm,
                            },
                        };
                        axis_rows.push(constraints.len());
                        constraints.push(Constraint {
                            sp,
                            origin: Origin::JointAxis { joint: j, which },
                            label: format!("{} axis {which}", jf.name),
                        });
                    }
                    axis = Some(w);
                    1
                }
            };
            joints.push(Joint {
                name: jf.name.clone(),
                kind: jf.kind,
                parent,
                child,
                point_parent: pp,
                point_child: pc,
                axis,
                point_rows,
                axis_rows,
                n_drivers: n_dr,
                driver_offset: n_drivers,
            });
            n_drivers += n_dr;
        }

        // ---- user scalar-product constraints
        for (k, cf) in file.constraints.iter().enumerate() {
            let p = format!("constraints[{k}]");
            let needle = Some(format!("\"{}\"", cf.name));
            let get = |vr: &crate::file::VectorRef, side: &str| {
                let b = body_index(&vr.body).ok_or_else(|| {
                    invalid(
                        format!("{p}.{side}.body"),
                        needle.clone(),
                        format!("unknown body {:?}", vr.body),
                    )
                })?;
                let (e, nr, _) = vector_expr(&bodies[b], &vr.vector).ok_or_else(|| {
                    invalid(
                        format!("{p}.{side}.vector"),
                        needle.clone(),
                        format!("unknown vector {:?}", vr.vector),
                    )
                })?;
                let nr = match nr {
                    NormRef::BodyLength(_) => NormRef::BodyLength(b),
                    x => x,
                };
                Ok::<_, ModelError>((e, nr))
            };
            let (a, an) = get(&cf.a, "a")?;
            let (b, bn) = get(&cf.b, "b")?;
            let c = cf
                .value
                .unwrap_or_else(|| dot(&a.eval(&qref), &b.eval(&qref)));
            constraints.push(Constraint {
                sp: ScalarProduct {
                    a,
                    b,
                    c,
                    kind: if cf.value.is_some() {
                        ParamKind::Fixed
                    } else {
                        ParamKind::Angle {
                            a_norm: an,
                            b_norm: bn,
                        }
                    },
                },
                origin: Origin::User { index: k },
                label: cf.name.clone(),
            });
        }

        // ---- markers
        let mut markers: Vec<Marker> = Vec::new();
        for (k, mf) in file.markers.iter().enumerate() {
            let p = format!("markers[{k}]");
            let needle = Some(format!("\"{}\"", mf.name));
            if markers.iter().any(|m| m.name == mf.name) {
                return Err(invalid(
                    format!("{p}.name"),
                    needle,
                    format!("duplicate marker name {:?}", mf.name),
                ));
            }
            if mf.bodies.is_empty() || mf.bodies.len() > 2 {
                return Err(invalid(
                    format!("{p}.bodies"),
                    needle,
                    "a marker belongs to one or two bodies".into(),
                ));
            }
            let mut attachments = Vec::new();
            for bn in &mf.bodies {
                let b = body_index(bn).ok_or_else(|| {
                    invalid(
                        format!("{p}.bodies"),
                        needle.clone(),
                        format!("unknown body {bn:?}"),
                    )
                })?;
                let c = match (mf.position, mf.local) {
                    (Some(pos), None) => bodies[b].local_of_reference_point(&pos),
                    (None, Some(c)) if mf.bodies.len() == 1 => Some(c),
                    // Not placed: estimated from a trial (eq. 19b).
                    (None, None) if mf.bodies.len() == 1 => Some([f64::NAN; 3]),
                    _ => {
                        return Err(invalid(
                            p,
                            needle,
                            "give either `position` or (one body only) `local`, or neither \
                             for a one-body marker to be placed from the trial"
                                .into(),
                        ))
                    }
                };
                let c = c.ok_or_else(|| {
                    invalid(p.clone(), needle.clone(), "cannot place the marker".into())
                })?;
                attachments.push((b, c));
            }
            let placed = mf.position.is_some() || mf.local.is_some();
            markers.push(Marker {
                name: mf.name.clone(),
                attachments,
                placed,
            });
        }
        // Every body must be measurable when the model has markers: at least three markers
        // not on one line (four not in one plane give the linear fit of eq. 19).
        if !markers.is_empty() {
            for (b, body) in bodies.iter().enumerate() {
                let pts: Vec<[f64; 3]> = markers
                    .iter()
                    .filter(|m| m.placed)
                    .flat_map(|m| m.attachments.iter())
                    .filter(|(mb, _)| *mb == b)
                    .map(|(_, c)| body::point(&body.reference, c))
                    .collect();
                let spread = non_collinear(&pts);
                if pts.len() < 3 || !spread {
                    return Err(invalid(
                        "markers".into(),
                        Some(format!("\"{}\"", body.name)),
                        format!(
                            "body {} has {} placed marker(s){}; at least 3 not on one line are needed",
                            body.name,
                            pts.len(),
                            if pts.len() >= 3 { " on one line" } else { "" }
                        ),
                    ));
                }
            }
        }
        // ---- forces
        let mut forces: Vec<ForceApplication> = Vec::new();
        for (k, ff) in file.forces.iter().enumerate() {
            let needle = Some(format!("\"{}\"", ff.name));
            if forces.iter().any(|f| f.name == ff.name) {
                return Err(invalid(
                    format!("forces[{k}].name"),
                    needle,
                    format!("duplicate force name {:?}", ff.name),
                ));
            }
            let b = body_index(&ff.body).ok_or_else(|| {
                invalid(
                    format!("forces[{k}].body"),
                    needle.clone(),
                    format!("unknown body {:?}", ff.body),
                )
            })?;
            forces.push(ForceApplication {
                name: ff.name.clone(),
                body: b,
            });
        }
        if file.gravity.iter().any(|g| !g.is_finite()) {
            return Err(invalid("gravity".into(), None, "non-finite gravity".into()));
        }

        let mut mass4 = Vec::new();
        let mut com_local = Vec::new();
        for (b, body) in bodies.iter().enumerate() {
            let p = format!("bodies[{b}]");
            mass4.push(
                body.mass_matrix_4()
                    .ok_or_else(|| invalid(p.clone(), None, "singular reference basis".into()))?,
            );
            com_local.push(
                body.com_local()
                    .ok_or_else(|| invalid(p, None, "cannot place the centre of mass".into()))?,
            );
        }
        let pattern =
            crate::constraints::JacobianPattern::from_constraints(&constraints, NB * bodies.len());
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
        global_ref(&self.bodies)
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
    pub fn pattern(&self) -> &crate::constraints::JacobianPattern {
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

    /// The joint axis unit vector ŵ(q) of a revolute joint.
    pub fn joint_axis(&self, j: usize, q: &[f64]) -> Option<[f64; 3]> {
        let w = self.joints[j].axis?.eval(q);
        let n = norm(&w);
        (n > 0.0).then(|| [w[0] / n, w[1] / n, w[2] / n])
    }

    /// Driver rows G (n_drivers × n, row-major, overwritten): row k is the generalised force
    /// of a unit couple about the joint's axis (revolute) or about global x, y, z (spherical),
    /// exerted by the parent on the child (and the opposite on the parent) (eq. 17). With
    /// M q̈ + C_qᵀλ + Gᵀμ = Q_e, the driving torque is τ = −μ.
    pub fn driver_rows(&self, q: &[f64], out: &mut [f64]) -> bool {
        let n = self.n_coords();
        out[..self.n_drivers * n].fill(0.0);
        let mut ok = true;
        for (j, joint) in self.joints.iter().enumerate() {
            let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            let mut first_couple = 0;
            // the couple directions (no allocation: at most three)
            let (dirs, n_dirs): ([[f64; 3]; 3], usize) = match joint.kind {
                JointKind::Revolute => match self.joint_axis(j, q) {
                    Some(w) => ([w, [0.0; 3], [0.0; 3]], 1),
                    None => {
                        ok = false;
                        continue;
                    }
                },
                JointKind::Spherical => (axes, 3),
                JointKind::Free => {
                    // rows 0–2: a unit force along x, y, z on the child at the joint point
                    // (generalised force Σ α_k e_d at the point's blocks, eq. 14)
                    for (d, e) in axes.iter().enumerate() {
                        let row = &mut out
                            [(joint.driver_offset + d) * n..(joint.driver_offset + d + 1) * n];
                        for t in joint.point_child.terms() {
                            for (i, ei) in e.iter().enumerate() {
                                row[t.start + i] += t.coef * ei;
                            }
                        }
                    }
                    first_couple = 3;
                    (axes, 3)
                }
            };
            for (kk, w) in dirs[..n_dirs].iter().enumerate() {
                let k = kk + first_couple;
                let row =
                    &mut out[(joint.driver_offset + k) * n..(joint.driver_offset + k + 1) * n];
                let mut g = [0.0; 12];
                let c = joint.child;
                ok &= body::couple_generalised_force(&q[NB * c..NB * c + NB], w, &mut g);
                row[NB * c..NB * c + NB].copy_from_slice(&g);
                if let Some(p) = joint.parent {
                    let mw = [-w[0], -w[1], -w[2]];
                    ok &= body::couple_generalised_force(&q[NB * p..NB * p + NB], &mw, &mut g);
                    row[NB * p..NB * p + NB].copy_from_slice(&g);
                }
            }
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

/// The reference configuration of all bodies concatenated.
fn global_ref(bodies: &[Body]) -> Vec<f64> {
    bodies.iter().flat_map(|b| b.reference).collect()
}

/// A global reference point as a vector expression on a body: exact basic points when it is
/// one, otherwise the four-term local-coordinate combination.
fn point_expr(body: &Body, p: &[f64; 3]) -> Option<Vec3Expr> {
    let q0 = &body.reference;
    let o = body.offset;
    let scale = body.reference_length().max(1e-3);
    for blk in [RI, RJ] {
        let d = [p[0] - q0[blk], p[1] - q0[blk + 1], p[2] - q0[blk + 2]];
        if norm(&d) <= 1e-12 * scale {
            return Some(Vec3Expr::block(o + blk));
        }
    }
    let c = body.local_of_reference_point(p)?;
    let n = body::shape(&c);
    let mut e = Vec3Expr::zero();
    for (a, na) in n.iter().enumerate() {
        e.push(o + 3 * a, *na);
    }
    Some(e)
}

/// Vectors of a body (r_j − r_i, u, v), or the ground's e_x, e_y, e_z.
fn candidate_vectors(bodies: &[Body], b: Option<usize>) -> Vec<(Vec3Expr, NormRef)> {
    match b {
        None => vec![
            (Vec3Expr::constant([1.0, 0.0, 0.0]), NormRef::Unit),
            (Vec3Expr::constant([0.0, 1.0, 0.0]), NormRef::Unit),
            (Vec3Expr::constant([0.0, 0.0, 1.0]), NormRef::Unit),
        ],
        Some(b) => ["rj-ri", "u", "v"]
            .iter()
            .filter_map(|nm| vector_expr(&bodies[b], nm))
            .map(|(e, nr, _)| {
                let nr = match nr {
                    NormRef::BodyLength(_) => NormRef::BodyLength(b),
                    x => x,
                };
                (e, nr)
            })
            .collect(),
    }
}

/// The pair of vectors whose projections on the plane normal to w span it best:
/// maximise |ŵ·(â₁ × â₂)| (the axis equations then detect every rotation of w).
fn best_pair(w: &[f64; 3], cands: &[(Vec3Expr, NormRef)], qref: &[f64]) -> (usize, usize) {
    let wn = norm(w);
    let unit = |v: [f64; 3]| {
        let n = norm(&v);
        [v[0] / n, v[1] / n, v[2] / n]
    };
    let wh = [w[0] / wn, w[1] / wn, w[2] / wn];
    let mut best = (0, 1, -1.0);
    for i in 0..cands.len() {
        for k in i + 1..cands.len() {
            let a = unit(cands[i].0.eval(qref));
            let b = unit(cands[k].0.eval(qref));
            let s = dot(&wh, &cross(&a, &b)).abs();
            if s > best.2 + 1e-12 {
                best = (i, k, s);
            }
        }
    }
    (best.0, best.1)
}

/// True when the points span at least a plane (three not on one line).
fn non_collinear(pts: &[[f64; 3]]) -> bool {
    use crate::expr::sub;
    let Some(p0) = pts.first() else { return false };
    let scale = pts.iter().map(|p| norm(&sub(p, p0))).fold(0.0f64, f64::max);
    if scale <= 0.0 {
        return false;
    }
    for a in pts {
        for b in pts {
            let c = cross(&sub(a, p0), &sub(b, p0));
            if norm(&c) > 1e-6 * scale * scale {
                return true;
            }
        }
    }
    false
}
