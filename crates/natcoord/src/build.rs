//! The steps of building a [`Model`](crate::Model) from a [`ModelFile`]: bodies, their
//! rigid-body rows (eq. 6), joints (eqs. 7–8, by [`crate::joint`]), user scalar products,
//! markers, forces and the constant mass data (eqs. 10–12), each validated with errors that
//! name the file, the JSON path and, where it can be located, the line.

use crate::body::{self, Body, Inertia, NB, RI, RJ, U, V};
use crate::error::ModelError;
use crate::expr::{cross, dot, norm, NormRef, ParamKind, ScalarProduct, Vec3Expr};
use crate::file::{BodyFile, MarkerFile, ModelFile, VectorRef};
use crate::joint::{build_joint, Joint};
use crate::model::{Constraint, ForceApplication, Marker, Origin};
use nalgebra::Matrix4;

/// Where a model comes from: its name in errors and, for a file, its text to locate lines.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Site<'a> {
    pub(crate) source: &'a str,
    pub(crate) text: Option<&'a str>,
}

impl Site<'_> {
    /// A validation error at the JSON `path`, located at the first occurrence of `needle`.
    pub(crate) fn invalid(
        &self,
        path: String,
        needle: Option<String>,
        message: String,
    ) -> ModelError {
        ModelError::Invalid {
            file: self.source.to_string(),
            line: needle.and_then(|n| locate(self.text, &n)),
            path,
            message,
        }
    }
}

/// The 1-based line of the first occurrence of `needle` (best effort).
fn locate(text: Option<&str>, needle: &str) -> Option<usize> {
    let text = text?;
    let pos = text.find(needle)?;
    Some(text[..pos].matches('\n').count() + 1)
}

/// Most bodies a model may have (a model file with more is refused at load): `process` of
/// a 1,000-body chain runs in about 0.3 GB; 10,000 bodies would ask the dense solvers for
/// tens of GB (docs/PERFORMANCE.md, "Large models").
pub const MAX_BODIES: usize = 1_000;

/// The reference configuration of all bodies concatenated.
pub(crate) fn global_ref(bodies: &[Body]) -> Vec<f64> {
    bodies.iter().flat_map(|b| b.reference).collect()
}

/// The bodies, validated: unique names, finite numbers, positive mass, unit u and v, a
/// regular basis.
pub(crate) fn bodies(file: &ModelFile, site: Site<'_>) -> Result<Vec<Body>, ModelError> {
    if file.bodies.is_empty() {
        return Err(site.invalid("bodies".into(), None, "the model has no body".into()));
    }
    if file.bodies.len() > MAX_BODIES {
        return Err(site.invalid(
            "bodies".into(),
            None,
            format!(
                "the model has {} bodies, more than the {MAX_BODIES} kinecon supports \
                 (natcoord::MAX_BODIES: the solvers' memory and time grow with the bodies)",
                file.bodies.len()
            ),
        ));
    }
    let mut bodies = Vec::with_capacity(file.bodies.len());
    for (b, bf) in file.bodies.iter().enumerate() {
        let body = body(b, bf, &bodies, site)?;
        bodies.push(body);
    }
    Ok(bodies)
}

fn body(b: usize, bf: &BodyFile, previous: &[Body], site: Site<'_>) -> Result<Body, ModelError> {
    let p = format!("bodies[{b}]");
    let invalid = |path: String, message: String| {
        site.invalid(path, Some(format!("\"{}\"", bf.name)), message)
    };
    if bf.name.is_empty() || bf.name == "ground" {
        return Err(invalid(
            format!("{p}.name"),
            format!("invalid body name {:?}", bf.name),
        ));
    }
    if previous.iter().any(|x| x.name == bf.name) {
        return Err(invalid(
            format!("{p}.name"),
            format!("duplicate body name {:?}", bf.name),
        ));
    }
    let all = [bf.ri, bf.rj, bf.u, bf.v, bf.com.unwrap_or([0.0; 3])];
    if all.iter().flatten().any(|x| !x.is_finite())
        || !bf.mass.is_finite()
        || bf.inertia.iter().flatten().any(|x| !x.is_finite())
    {
        return Err(invalid(p, "non-finite number".into()));
    }
    if bf.mass <= 0.0 {
        return Err(invalid(
            format!("{p}.mass"),
            format!("mass must be positive (got {})", bf.mass),
        ));
    }
    if bf.mass > MAX_BODY_MASS_KG {
        return Err(invalid(
            format!("{p}.mass"),
            format!(
                "a mass of {} kg is beyond the {MAX_BODY_MASS_KG:e} kg kinecon accepts (units?)",
                bf.mass
            ),
        ));
    }
    if let Err(m) = check_inertia(&bf.inertia) {
        return Err(invalid(format!("{p}.inertia"), m));
    }
    for (nm, vec) in [("u", bf.u), ("v", bf.v)] {
        if (norm(&vec) - 1.0).abs() > 1e-6 {
            return Err(invalid(
                format!("{p}.{nm}"),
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
        anatomical: None,
    };
    let x = body::basis(&body.reference);
    if x.determinant().abs() < 1e-9 * body.reference_length().max(1e-12) {
        return Err(invalid(
            p,
            "degenerate body basis: r_j − r_i, u and v must not be coplanar".into(),
        ));
    }
    let anatomical = match &bf.anatomical {
        None => None,
        Some(f) => Some(
            anatomical_coefficients(f, &x).map_err(|m| invalid(format!("{p}.anatomical"), m))?,
        ),
    };
    Ok(Body { anatomical, ..body })
}

/// The largest body mass accepted, kg (a bound against unit slips and garbage: no
/// mechanism of the field comes near it).
pub const MAX_BODY_MASS_KG: f64 = 1e6;

/// An inertia tensor must be a rigid body's: symmetric (to 10⁻⁹ of its largest entry),
/// positive definite, and each principal moment at most the sum of the other two (the
/// triangle inequality of I₁ = ∫(y² + z²) dm …, to 10⁻⁹ of the largest).
fn check_inertia(i: &[[f64; 3]; 3]) -> Result<(), String> {
    let m = nalgebra::Matrix3::from_fn(|r, c| i[r][c]);
    let scale = m.abs().max();
    if (m - m.transpose()).abs().max() > 1e-9 * scale {
        return Err(format!("not symmetric: {i:?} (kg·m²)"));
    }
    let e = m.symmetric_eigenvalues();
    let (lo, hi) = (e.min(), e.max());
    if !(lo > 0.0) {
        return Err(format!(
            "not positive definite: principal moments {:.3e}, {:.3e}, {:.3e} kg·m² (every one must be > 0)",
            e[0], e[1], e[2]
        ));
    }
    if hi > e.sum() - hi + 1e-9 * hi {
        return Err(format!(
            "principal moments {:.3e}, {:.3e}, {:.3e} kg·m² break the triangle inequality (the largest exceeds the sum of the other two): not a rigid body's",
            e[0], e[1], e[2]
        ));
    }
    Ok(())
}

/// A = X_ref⁻¹ [x̂ ŷ ẑ] of an anatomical frame, which must be orthonormal and right-handed
/// to 10⁻⁶.
fn anatomical_coefficients(
    f: &crate::file::AnatomicalFile,
    x: &nalgebra::Matrix3<f64>,
) -> Result<nalgebra::Matrix3<f64>, String> {
    let all = [f.x, f.y, f.z];
    if all.iter().flatten().any(|v| !v.is_finite()) {
        return Err("non-finite number".into());
    }
    let m = nalgebra::Matrix3::from_columns(&all.map(nalgebra::Vector3::from));
    let off = (m.transpose() * m - nalgebra::Matrix3::identity())
        .abs()
        .max();
    if off > 1e-6 {
        return Err(format!(
            "x, y, z must be orthonormal unit vectors (largest |FᵀF − I| entry {off:.2e})"
        ));
    }
    if m.determinant() < 0.0 {
        return Err("x, y, z must be right-handed (z = x × y)".into());
    }
    x.try_inverse()
        .map(|xi| xi * m)
        .ok_or_else(|| "degenerate body basis".into())
}

/// The six rigid-body rows of every body (eq. 6), constants from the reference
/// configuration (the model-file parameters).
pub(crate) fn rigid_body_rows(bodies: &[Body], qref: &[f64]) -> Vec<Constraint> {
    let mut constraints = Vec::with_capacity(6 * bodies.len());
    for (b, body) in bodies.iter().enumerate() {
        let o = body.offset;
        let mut d = Vec3Expr::block(o + RJ);
        d.push(o + RI, -1.0);
        let u = Vec3Expr::block(o + U);
        let v = Vec3Expr::block(o + V);
        let len = NormRef::BodyLength(b);
        let angle = |a_norm, b_norm| ParamKind::Angle { a_norm, b_norm };
        let rows: [(Vec3Expr, Vec3Expr, ParamKind, &str); 6] = [
            (d, d, ParamKind::SquaredLength, "|rj-ri|^2"),
            (u, u, ParamKind::Fixed, "u.u"),
            (v, v, ParamKind::Fixed, "v.v"),
            (d, u, angle(len, NormRef::Unit), "(rj-ri).u"),
            (d, v, angle(len, NormRef::Unit), "(rj-ri).v"),
            (u, v, angle(NormRef::Unit, NormRef::Unit), "u.v"),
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
                sp.product(qref)
            };
            constraints.push(Constraint {
                sp,
                origin: Origin::RigidBody { body: b, which },
                label: format!("{} {lab}", body.name),
            });
        }
    }
    constraints
}

/// The joints in file order, their rows appended to `rows` (eqs. 7–8).
pub(crate) fn joints(
    file: &ModelFile,
    site: Site<'_>,
    bodies: &[Body],
    qref: &[f64],
    rows: &mut Vec<Constraint>,
) -> Result<Vec<Joint>, ModelError> {
    let mut joints: Vec<Joint> = Vec::with_capacity(file.joints.len());
    for (j, jf) in file.joints.iter().enumerate() {
        let joint = build_joint(site, jf, j, bodies, qref, &joints, rows)?;
        joints.push(joint);
    }
    Ok(joints)
}

/// The user scalar-product constraints a·b = value (eq. 3), appended to `rows`.
pub(crate) fn user_rows(
    file: &ModelFile,
    site: Site<'_>,
    bodies: &[Body],
    qref: &[f64],
    rows: &mut Vec<Constraint>,
) -> Result<(), ModelError> {
    for (k, cf) in file.constraints.iter().enumerate() {
        let p = format!("constraints[{k}]");
        let needle = Some(format!("\"{}\"", cf.name));
        let get = |vr: &VectorRef, side: &str| {
            let b = bodies
                .iter()
                .position(|b| b.name == vr.body)
                .ok_or_else(|| {
                    site.invalid(
                        format!("{p}.{side}.body"),
                        needle.clone(),
                        format!("unknown body {:?}", vr.body),
                    )
                })?;
            bodies[b].vector_expr(&vr.vector).ok_or_else(|| {
                site.invalid(
                    format!("{p}.{side}.vector"),
                    needle.clone(),
                    format!("unknown vector {:?}", vr.vector),
                )
            })
        };
        let (a, an) = get(&cf.a, "a")?;
        let (b, bn) = get(&cf.b, "b")?;
        let c = cf
            .value
            .unwrap_or_else(|| dot(&a.eval(qref), &b.eval(qref)));
        let kind = if cf.value.is_some() {
            ParamKind::Fixed
        } else {
            ParamKind::Angle {
                a_norm: an,
                b_norm: bn,
            }
        };
        rows.push(Constraint {
            sp: ScalarProduct { a, b, c, kind },
            origin: Origin::User { index: k },
            label: cf.name.clone(),
        });
    }
    Ok(())
}

/// The markers, and the check that every body is measurable when there are markers.
pub(crate) fn markers(
    file: &ModelFile,
    site: Site<'_>,
    bodies: &[Body],
) -> Result<Vec<Marker>, ModelError> {
    let mut markers: Vec<Marker> = Vec::with_capacity(file.markers.len());
    for (k, mf) in file.markers.iter().enumerate() {
        let marker = marker(k, mf, &markers, site, bodies)?;
        markers.push(marker);
    }
    check_measurable(&markers, site, bodies)?;
    Ok(markers)
}

fn marker(
    k: usize,
    mf: &MarkerFile,
    previous: &[Marker],
    site: Site<'_>,
    bodies: &[Body],
) -> Result<Marker, ModelError> {
    let p = format!("markers[{k}]");
    let invalid = |path: String, message: String| {
        site.invalid(path, Some(format!("\"{}\"", mf.name)), message)
    };
    if previous.iter().any(|m| m.name == mf.name) {
        return Err(invalid(
            format!("{p}.name"),
            format!("duplicate marker name {:?}", mf.name),
        ));
    }
    if mf.bodies.is_empty() || mf.bodies.len() > 2 {
        return Err(invalid(
            format!("{p}.bodies"),
            "a marker belongs to one or two bodies".into(),
        ));
    }
    let mut attachments = Vec::with_capacity(mf.bodies.len());
    for bn in &mf.bodies {
        let b = bodies
            .iter()
            .position(|b| &b.name == bn)
            .ok_or_else(|| invalid(format!("{p}.bodies"), format!("unknown body {bn:?}")))?;
        let c = match (mf.position, mf.local) {
            (Some(pos), None) => bodies[b].local_of_reference_point(&pos),
            (None, Some(c)) if mf.bodies.len() == 1 => Some(c),
            // Not placed: estimated from a trial (eq. 19b).
            (None, None) if mf.bodies.len() == 1 => Some([f64::NAN; 3]),
            _ => {
                return Err(invalid(
                    p,
                    "give either `position` or (one body only) `local`, or neither \
                     for a one-body marker to be placed from the trial"
                        .into(),
                ))
            }
        };
        let c = c.ok_or_else(|| invalid(p.clone(), "cannot place the marker".into()))?;
        attachments.push((b, c));
    }
    let weight = mf.weight.unwrap_or(1.0);
    if !(weight > 0.0 && weight.is_finite()) {
        return Err(invalid(
            format!("{p}.weight"),
            format!(
                "the weight of marker {:?} must be finite and > 0, got {weight}",
                mf.name
            ),
        ));
    }
    Ok(Marker {
        name: mf.name.clone(),
        attachments,
        placed: mf.position.is_some() || mf.local.is_some(),
        weight,
    })
}

/// Every body must be measurable when the model has markers: at least three placed markers
/// not on one line (four not in one plane give the linear fit of eq. 19).
fn check_measurable(markers: &[Marker], site: Site<'_>, bodies: &[Body]) -> Result<(), ModelError> {
    if markers.is_empty() {
        return Ok(());
    }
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
            return Err(site.invalid(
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
    Ok(())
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

/// The external forces (unique names, known bodies), then the gravity check.
pub(crate) fn forces(
    file: &ModelFile,
    site: Site<'_>,
    bodies: &[Body],
) -> Result<Vec<ForceApplication>, ModelError> {
    let mut forces: Vec<ForceApplication> = Vec::with_capacity(file.forces.len());
    for (k, ff) in file.forces.iter().enumerate() {
        let needle = Some(format!("\"{}\"", ff.name));
        if forces.iter().any(|f| f.name == ff.name) {
            return Err(site.invalid(
                format!("forces[{k}].name"),
                needle,
                format!("duplicate force name {:?}", ff.name),
            ));
        }
        let b = bodies
            .iter()
            .position(|b| b.name == ff.body)
            .ok_or_else(|| {
                site.invalid(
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
        return Err(site.invalid("gravity".into(), None, "non-finite gravity".into()));
    }
    Ok(forces)
}

/// The constant mass data of the bodies: M̄_b (eq. 10–12) and the centres of mass in local
/// coordinates.
pub(crate) type MassData = (Vec<Matrix4<f64>>, Vec<[f64; 3]>);

/// The bodies' [`MassData`].
pub(crate) fn mass_data(bodies: &[Body], site: Site<'_>) -> Result<MassData, ModelError> {
    let mut mass4 = Vec::with_capacity(bodies.len());
    let mut com_local = Vec::with_capacity(bodies.len());
    for (b, body) in bodies.iter().enumerate() {
        let p = format!("bodies[{b}]");
        mass4.push(
            body.mass_matrix_4()
                .ok_or_else(|| site.invalid(p.clone(), None, "singular reference basis".into()))?,
        );
        com_local.push(
            body.com_local()
                .ok_or_else(|| site.invalid(p, None, "cannot place the centre of mass".into()))?,
        );
    }
    Ok((mass4, com_local))
}
