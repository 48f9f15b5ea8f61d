//! The paper's point on a circle (its eqs. 17–22): the minimal-norm correction is radial,
//! the two basic solutions are not.

use driven::circle::{angle_to_radius, Circle};

#[test]
fn minimal_norm_correction_is_radial_basic_solutions_are_not() {
    let c = Circle { radius: 2.0 };
    for p in [[1.3f64, 1.9], [-0.7, 1.6], [1.9, -1.1], [-1.2, -1.35]] {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let closest = [2.0 * p[0] / r, 2.0 * p[1] / r];
        // One closed-form step is along the radius.
        let s = c.minimal_norm_step(p);
        assert!((p[0] * s[1] - p[1] * s[0]).abs() < 1e-15, "step not radial");
        // Iterated by the projection crate: the closest point of the circle.
        let (m, rep) = c.minimal_norm(p);
        assert!(rep.is_ok(), "{rep:?}");
        assert!((m[0] - closest[0]).abs() < 1e-13 && (m[1] - closest[1]).abs() < 1e-13);
        assert!(angle_to_radius(p, m) < 1e-12);
        let dm = ((m[0] - p[0]).powi(2) + (m[1] - p[1]).powi(2)).sqrt();
        assert!((dm - (r - 2.0).abs()).abs() < 1e-13);
        for b in [c.basic_fix_x(p), c.basic_fix_y(p)] {
            let b = b.expect("inside the strip");
            assert!(
                (b[0] * b[0] + b[1] * b[1] - 4.0).abs() < 1e-13,
                "on the circle"
            );
            let a = angle_to_radius(p, b);
            assert!(a > 0.1, "basic solution radial? angle {a}");
            let db = ((b[0] - p[0]).powi(2) + (b[1] - p[1]).powi(2)).sqrt();
            assert!(
                db > dm,
                "basic solution moved less than the minimal-norm one"
            );
        }
    }
    // Fixing a coordinate larger than R has no basic solution at all.
    assert!(c.basic_fix_x([2.2, 0.3]).is_none());
    assert!(c.minimal_norm([2.2, 0.3]).1.is_ok());
}
