//! The model against the independent oracle (`tests/data/vectors.json`: exact arithmetic, 400
//! cases, n = 1..4, q = 0..4, every λ regime): the f64 reference, its num-dual gradient, and the
//! controller on the generated kernels.

mod common;

use common::{assert_oracle, cases, num};
use lbcs::reference;

#[test]
fn the_oracle_covers_every_n_q_and_lambda_regime() {
    let cases = cases();
    assert_eq!(cases.len(), 400);
    for regime in ["interior", "clamp0", "clamp1"] {
        assert!(
            cases
                .iter()
                .any(|c| c.expected.lambda_regime.iter().any(|r| r == regime)),
            "no case in regime {regime}"
        );
    }
}

#[test]
fn reference_value_and_num_dual_gradient_match_the_oracle() {
    for case in cases() {
        let (links, globals, obstacles) = (case.links(), case.globals(), case.obstacles());
        let model = lbcs::Model {
            links: &links,
            globals: &globals,
            obstacles: &obstacles,
            coverage: lbcs::Coverage::Prismatic,
        };
        let (theta, r) = (case.state.theta, &case.state.r);
        let id = &case.id;
        let (e, noise) = (&case.expected, &case.float64_noise);

        let value = reference::value(&model, theta, r).unwrap();
        assert_oracle(id, "L (f64 reference)", value, num(&e.l), noise.l);

        let reference::DynValueGradient {
            value,
            d_theta,
            d_r,
        } = reference::value_gradient(&model, theta, r).unwrap();
        assert_oracle(id, "L (num-dual)", value, num(&e.l), noise.l);
        assert_oracle(
            id,
            "∂L/∂θ (num-dual)",
            d_theta,
            num(&e.dl_dtheta),
            noise.dl_dtheta,
        );
        for (k, (&got, want)) in d_r.iter().zip(&e.dl_dr).enumerate() {
            assert_oracle(
                id,
                &format!("∂L/∂r_{k} (num-dual)"),
                got,
                num(want),
                noise.dl_dr[k],
            );
        }
    }
}

#[test]
fn controller_matches_the_oracle_on_every_case() {
    for case in cases() {
        let controller = case.controller();
        let (e, noise) = (&case.expected, &case.float64_noise);
        let id = &case.id;
        let out = controller.control(case.state.theta, &case.state.r).unwrap();
        let s = out.scalars;
        assert_oracle(id, "L", s.value, num(&e.l), noise.l);
        assert_oracle(id, "∂L/∂θ", s.d_theta, num(&e.dl_dtheta), noise.dl_dtheta);
        assert_oracle(
            id,
            "ω",
            s.omega,
            num(&e.omega),
            case.params.mu * noise.dl_dtheta,
        );
        assert_oracle(id, "L̇", s.l_dot, num(&e.ldot), noise.ldot);
        for k in 0..case.n {
            let noise_r = noise.dl_dr[k];
            assert_oracle(
                id,
                &format!("∂L/∂r_{k}"),
                out.d_r[k],
                num(&e.dl_dr[k]),
                noise_r,
            );
            let noise_v = case.params.phi[k] * noise_r;
            assert_oracle(id, &format!("v_{k}"), out.v[k], num(&e.v[k]), noise_v);
        }
        // The value-only kernel agrees too.
        let value = controller.value(case.state.theta, &case.state.r).unwrap();
        assert_oracle(id, "L (value kernel)", value, num(&e.l), noise.l);
    }
}
