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
    let before = errors.len();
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
    if errors.len() == before {
        errors.extend(far_obstacle_errors(model));
    }
}

/// How far an obstacle's disk may reach from the base, arm included: below `2^510`, `W_i`'s
/// squares and their sum stay below `f64::MAX` (`2·(2^510)² + (2^510)² < 2^1024`) at every pose.
const FAR_LIMIT: f64 = f64::from_bits((1023 + 510) << 52);

/// An obstacle so far from the arm that `W_i = ½(d² − ro²)` overflows f64 somewhere within the
/// arm's reach: `L` is then `inf − inf` at some pose, and a run that reached it would end in an
/// overflow no physical arm saw. The error names the obstacle's largest number, or the arm's
/// `base` or `r_max` (their sum `Σ r_max`) where the arm's own reach is what is too long.
fn far_obstacle_errors<'a>(model: &'a Model<'_>) -> impl Iterator<Item = ScenarioError> + 'a {
    let reach = model.length();
    model.obstacles.iter().enumerate().filter_map(move |(i, o)| {
        let extent = o.ox.hypot(o.oy) + o.ro + reach;
        if extent < FAR_LIMIT {
            return None;
        }
        let (ox, oy, ro) = (("ox", o.ox.abs(), o.ox), ("oy", o.oy.abs(), o.oy), ("ro", o.ro, o.ro));
        let (name, size, value) = [oy, ro]
            .into_iter()
            .fold(ox, |a, b| if b.1 > a.1 { b } else { a });
        Some(if reach > size {
            let base = model.globals.base;
            let (field, value) = if base >= reach - base {
                ("arm.base", base)
            } else {
                ("arm.r_max", reach - base)
            };
            ScenarioError::OutOfRange {
                field: field.into(),
                value,
                reason: "makes the arm too long: with an obstacle, W = ½(d² − ro²) overflows f64 within its reach (the obstacle's distance, radius and l + Σ r_max must add up to less than 2^510)",
            }
        } else {
            ScenarioError::OutOfRange {
                field: format!("obstacles[{i}].{name}"),
                value,
                reason: "is too far from the arm: W = ½(d² − ro²) overflows f64 within its reach (the obstacle's distance, radius and the arm's reach must add up to less than 2^510)",
            }
        })
    })
}
