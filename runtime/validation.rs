//! One validator for the numbers of a model, with the field paths of a scenario file
//! (`arm.r_max[2]`, `gains.mu`, `obstacles[0].ro`), used by [`Scenario::check`](crate::Scenario::check)
//! and by [`DynController::from_model`](crate::DynController::from_model) alike; and the diagnosis
//! of gains too large for f64.

use crate::parameters::Sign;
use crate::{Model, Pose, Scenario, ScenarioError};

/// `value` must be finite; `field` names it in the error.
pub(crate) fn require_finite(
    field: impl FnOnce() -> String,
    value: f64,
) -> Result<(), ScenarioError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::NotFinite {
            field: field(),
            value,
        })
    }
}

/// `value` must be finite and positive; `field` names it in the error.
pub(crate) fn require_positive(
    field: impl FnOnce() -> String,
    value: f64,
) -> Result<(), ScenarioError> {
    if !value.is_finite() {
        return Err(ScenarioError::NotFinite {
            field: field(),
            value,
        });
    }
    if value > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::NotPositive {
            field: field(),
            value,
        })
    }
}

/// Every problem with the numbers of the model and the gains `μ`, `φ_k`, into `errors`: each
/// length, limit and gain positive and finite, the target and obstacle centres finite, and one
/// `φ_k` per link.
pub(crate) fn model_errors(
    model: &Model<'_>,
    mu: f64,
    phi: &[f64],
    errors: &mut Vec<ScenarioError>,
) {
    let n = model.links.len();
    if n == 0 {
        errors.push(ScenarioError::NoLinks);
    }
    if phi.len() != n {
        errors.push(ScenarioError::LengthMismatch {
            field: "gains.phi".into(),
            len: phi.len(),
            expected: n,
        });
    }
    crate::parameters::visit_numbers(model, mu, phi, |field, value, sign| {
        let field = || field.to_string();
        errors.extend(
            match sign {
                Sign::Positive => require_positive(field, value),
                Sign::Any => require_finite(field, value),
            }
            .err(),
        );
    });
}

/// Names the gain that makes `L`, its gradient or the control law overflow at the initial state
/// of `scenario` (whose numbers are valid and whose start is inside the domain).
///
/// `L = H·(α + Σ γ_k/Q_k + Σ Υ_k/S_k + Σ β_i/W_i)`: if `L` itself overflows, the culprit is the
/// largest term of the bracket; if only the gradient or `μ (∂L/∂θ)²`, `φ_k (∂L/∂r_k)²` do, it is
/// the larger of the bracket's largest gain and the largest velocity gain.
pub(crate) fn diagnose_overflow(scenario: &Scenario) -> ScenarioError {
    let (gains, initial) = (&scenario.gains, &scenario.initial);
    let pose = Pose::new(initial.theta, scenario.arm.base, &initial.r);
    let mut terms = vec![("gains.alpha".to_string(), gains.alpha, gains.alpha)];
    for (k, (&r, &r_max)) in initial.r.iter().zip(&scenario.arm.r_max).enumerate() {
        terms.push((
            format!("gains.gamma[{k}]"),
            gains.gamma[k],
            gains.gamma[k] / (r_max - r),
        ));
        terms.push((
            format!("gains.upsilon[{k}]"),
            gains.upsilon[k],
            gains.upsilon[k] / r,
        ));
    }
    for (i, o) in scenario.obstacles.iter().enumerate() {
        let w = lbcs_model::obstacle_clearance(&pose, o, scenario.coverage);
        terms.push((format!("obstacles[{i}].beta"), o.beta, o.beta / w));
    }
    let bracket: f64 = terms.iter().map(|t| t.2).sum();
    let (x, y) = pose.end_effector();
    let h = 0.5 * ((x - scenario.target.a).powi(2) + (y - scenario.target.b).powi(2));
    let term = terms
        .iter()
        .max_by(|a, b| a.2.abs().total_cmp(&b.2.abs()))
        .cloned()
        .unwrap_or_default();
    if !(h * bracket).is_finite() {
        return ScenarioError::Overflow {
            field: term.0,
            value: term.1,
            quantity: "L = H·(α + Σ γ/Q + Σ Υ/S + Σ β/W)",
        };
    }
    let velocity = std::iter::once(("gains.mu".to_string(), gains.mu))
        .chain(
            gains
                .phi
                .iter()
                .enumerate()
                .map(|(k, &p)| (format!("gains.phi[{k}]"), p)),
        )
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or_default();
    let (field, value) = if velocity.1 >= term.2 {
        velocity
    } else {
        (term.0, term.1)
    };
    ScenarioError::Overflow {
        field,
        value,
        quantity: "the gradient of L or the control law (ω, v, L̇)",
    }
}
