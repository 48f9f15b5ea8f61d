//! Angle drivers: the exact gradient θ_q and the quadratic term q̇ᵀ∇²θ q̇ against finite
//! differences, on and off the constraint manifold.

mod common;

use driven::{angle_drivers, DrivenSystem};
use proptest::prelude::*;

fn angles() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-3.0f64..3.0, 4)
}

fn vec48(scale: f64) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-scale..scale, 48)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn gradient_and_quadratic_term_match_finite_differences(
        theta in angles(), noise in vec48(0.02), v in vec48(1.0), a in vec48(1.0)
    ) {
        let model = common::model();
        let sys = DrivenSystem::new(&model).expect("driven");
        let (q_on, rep) = sys.solve_position(&theta, &model.reference_q());
        prop_assume!(rep.is_ok());
        // Off the manifold as well (Newton iterates are).
        let q: Vec<f64> = q_on.iter().zip(&noise).map(|(x, e)| x + e).collect();
        for d in angle_drivers(&model) {
            let f = |x: &[f64]| d.raw(x);
            let mut g = vec![0.0; 48];
            d.add_gradient(&q, &mut g);
            let h = 1e-6;
            for i in 0..48 {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                // raw angles live in (−π, π]: difference them modulo 2π
                let fd = driven::wrap_angle(f(&qp) - f(&qm)) / (2.0 * h);
                prop_assert!((fd - g[i]).abs() < 1e-6 * (1.0 + g[i].abs()), "∂θ/∂q[{i}]: {} vs {fd}", g[i]);
            }
            // Along the path q(t) = q + t v + t²/2 a: θ̇ = θ_q v, θ̈ = θ_q a + vᵀ∇²θ v.
            let path = |t: f64| -> Vec<f64> {
                q.iter().zip(&v).zip(&a).map(|((x, vi), ai)| x + t * vi + 0.5 * t * t * ai).collect()
            };
            let (rate, acc) = d.rates(&q, &v, Some(&a));
            let (_, quad) = d.rates(&q, &v, None);
            let s = 1e-4;
            let (fp, f0, fm) = (f(&path(s)), f(&q), f(&path(-s)));
            let fd1 = driven::wrap_angle(fp - fm) / (2.0 * s);
            let fd2 = (driven::wrap_angle(fp - f0) - driven::wrap_angle(f0 - fm)) / (s * s);
            let grad_a: f64 = g.iter().zip(&a).map(|(x, y)| x * y).sum();
            let grad_v: f64 = g.iter().zip(&v).map(|(x, y)| x * y).sum();
            prop_assert!((rate - grad_v).abs() < 1e-12 * (1.0 + rate.abs()));
            prop_assert!((rate - fd1).abs() < 1e-5 * (1.0 + rate.abs()), "θ̇ {rate} vs {fd1}");
            prop_assert!((acc - fd2).abs() < 1e-3 * (1.0 + acc.abs()), "θ̈ {acc} vs {fd2}");
            prop_assert!((acc - (grad_a + quad)).abs() < 1e-10 * (1.0 + acc.abs()));
        }
    }

    #[test]
    fn position_analysis_returns_the_target_angles(theta in angles()) {
        let model = common::model();
        let sys = DrivenSystem::new(&model).expect("driven");
        let (q, rep) = sys.solve_position(&theta, &model.reference_q());
        prop_assume!(rep.is_ok());
        let back = sys.angles(&q);
        for (b, t) in back.iter().zip(&theta) {
            prop_assert!(driven::wrap_angle(b - t).abs() < 1e-11);
        }
    }
}
