//! One validator for the numbers of a model, with the field paths of a scenario file
//! (`arm.r_max[2]`, `gains.mu`, `obstacles[0].ro`), used by [`Scenario::check`](crate::Scenario::check)
//! and by [`DynController::from_model`](crate::DynController::from_model) alike.

use crate::parameters::Sign;
use crate::{Model, ScenarioError};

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
