//! One validator for the numbers of a model, with the field paths of a scenario file
//! (`arm.r_max[2]`, `gains.mu`, `obstacles[0].ro`), used by [`Scenario::check`](crate::Scenario::check)
//! and by [`DynController::from_model`](crate::DynController::from_model) alike.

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
    let mut positive = |field: &dyn Fn() -> String, value: f64| {
        errors.extend(require_positive(field, value).err());
    };
    let g = model.globals;
    positive(&|| "arm.base".into(), g.base);
    for (k, link) in model.links.iter().enumerate() {
        positive(&|| format!("arm.r_max[{k}]"), link.r_max);
    }
    positive(&|| "gains.alpha".into(), g.alpha);
    positive(&|| "gains.mu".into(), mu);
    for (k, link) in model.links.iter().enumerate() {
        positive(&|| format!("gains.gamma[{k}]"), link.gamma);
        positive(&|| format!("gains.upsilon[{k}]"), link.upsilon);
    }
    for (k, &phi) in phi.iter().enumerate() {
        positive(&|| format!("gains.phi[{k}]"), phi);
    }
    for (i, o) in model.obstacles.iter().enumerate() {
        positive(&|| format!("obstacles[{i}].ro"), o.ro);
        positive(&|| format!("obstacles[{i}].beta"), o.beta);
    }
    let mut finite = |field: &dyn Fn() -> String, value: f64| {
        errors.extend(require_finite(field, value).err());
    };
    finite(&|| "target.a".into(), g.a);
    finite(&|| "target.b".into(), g.b);
    for (i, o) in model.obstacles.iter().enumerate() {
        finite(&|| format!("obstacles[{i}].ox"), o.ox);
        finite(&|| format!("obstacles[{i}].oy"), o.oy);
    }
}
