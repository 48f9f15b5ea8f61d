//! The paper's worked example (eqs. 17–22): a point perturbed off the circle
//! x² + y² = R², corrected by the minimal-norm (pseudo-inverse) step and by the two basic
//! solutions.
//!
//! ```text
//! cargo run -p driven --example circle
//! ```

use driven::circle::{angle_to_radius, Circle};

fn main() {
    let c = Circle { radius: 1.0 };
    let p: [f64; 2] = [0.8, 0.9]; // |p| = 1.204
    println!(
        "R = 1, perturbed point p = ({}, {}), |p| = {:.4}",
        p[0],
        p[1],
        (p[0] * p[0] + p[1] * p[1]).sqrt()
    );
    let s = c.minimal_norm_step(p);
    println!(
        "one minimal-norm step Δq = −C_qᵀ(C_qC_qᵀ)⁻¹C = ({:.5}, {:.5})",
        s[0], s[1]
    );
    let (m, rep) = c.minimal_norm(p);
    let show = |name: &str, q: [f64; 2]| {
        let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        println!(
            "{name:<28} ({:+.6}, {:+.6})  |Δ| = {d:.6}  angle to the radius = {:.2}°",
            q[0],
            q[1],
            angle_to_radius(p, q).to_degrees()
        );
    };
    println!("| correction | point | |Δ| | angle to radius |");
    show(&format!("minimal norm ({} it.)", rep.iterations), m);
    if let Some(b) = c.basic_fix_x(p) {
        show("basic, x fixed", b);
    }
    if let Some(b) = c.basic_fix_y(p) {
        show("basic, y fixed", b);
    }
}
