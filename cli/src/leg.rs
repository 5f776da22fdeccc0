//! Which leg of a scenario's route `eval` and `analyze` evaluate `L` in: with waypoints, each leg
//! has its own `L`, and a state alone does not say which leg a run is on.

use lbcs::{DynController, Scenario, ScenarioError};
use serde::Serialize;

/// A leg of a route with waypoints, as the output names it: its index and where it drives to.
#[derive(Debug, Serialize)]
pub struct Leg {
    /// The index of the waypoint, or the number of waypoints for the target.
    pub index: usize,
    /// `"waypoints[i]"` or `"target"`.
    pub to: String,
    pub a: f64,
    pub b: f64,
}

impl Leg {
    /// Leg `index` of the scenario's route, if it has waypoints (without them, the one leg drives
    /// to the target and needs no name).
    pub fn of(scenario: &Scenario, index: usize) -> Option<Leg> {
        let target = scenario.route().nth(index)?;
        let to = if index < scenario.waypoints.len() {
            format!("waypoints[{index}]")
        } else {
            "target".to_string()
        };
        let (a, b) = (target.a, target.b);
        (!scenario.waypoints.is_empty()).then_some(Leg { index, to, a, b })
    }
}

/// The leg asked for, if the route has it; else an error that says what the route has. (Without
/// a request, the callers evaluate the leg a run from the state drives on,
/// [`Scenario::starting_leg`].)
pub fn checked(scenario: &Scenario, asked: Option<usize>) -> Result<Option<usize>, String> {
    let last = scenario.waypoints.len();
    let Some(leg) = asked.filter(|&leg| leg > last) else {
        return Ok(asked);
    };
    if last == 0 {
        Err(format!(
            "leg {leg}: the scenario has no waypoints, so its one leg is 0 (to the target)"
        ))
    } else {
        Err(format!(
            "leg {leg}: the route has legs 0 to {last} (leg i drives to waypoints[i], leg {last} \
             to the target)"
        ))
    }
}

/// The controller of leg `index` (a [`checked`] one): the scenario's, driving to that leg's
/// target.
pub fn controller(scenario: &Scenario, index: usize) -> Result<DynController, ScenarioError> {
    let target = *scenario.route().nth(index).expect("a leg of the route");
    scenario.leg(target).controller()
}
