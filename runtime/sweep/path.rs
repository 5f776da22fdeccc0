//! Field paths of the scenario schema (`target.a`, `gains.phi[1]`, `obstacles[0].ox`, …): parsing
//! and setting one number of a [`Scenario`].

use std::fmt;

use crate::Scenario;

/// Why a field path cannot be used. Every variant names the path as written.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PathError {
    /// The path does not name a number of the scenario schema.
    #[error("`{path}` is not a field of the scenario: {reason}")]
    Unknown {
        /// The path as written.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The index is past the end of the list in this scenario.
    #[error("`{path}`: index {index} is out of range ({list} has {len} entries)")]
    IndexOutOfRange {
        /// The path as written.
        path: String,
        /// The index.
        index: usize,
        /// The list, such as `obstacles` or `gains.phi`.
        list: &'static str,
        /// Its length.
        len: usize,
    },
}

/// The paths that [`FieldPath::parse`] accepts, for error messages and documentation.
pub const KNOWN_PATHS: &str = "arm.base, arm.r_max[k], target.a, target.b, target.radius, \
     gains.alpha, gains.mu, gains.gamma[k], gains.upsilon[k], gains.phi[k], obstacles[i].ox, \
     obstacles[i].oy, obstacles[i].ro, obstacles[i].beta, waypoints[i].a, waypoints[i].b, \
     waypoints[i].radius, initial.theta, initial.r[k] \
     (a per-link list without [k] sets every link)";

/// A number of the scenario, or a per-link list (every entry, or one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Place {
    Base,
    Alpha,
    Mu,
    TargetA,
    TargetB,
    TargetRadius,
    Theta,
    List(List, Option<usize>),
    Obstacle(usize, ObstacleField),
    Waypoint(usize, WaypointField),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum List {
    RMax,
    Gamma,
    Upsilon,
    Phi,
    InitialR,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WaypointField {
    A,
    B,
    Radius,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ObstacleField {
    Ox,
    Oy,
    Ro,
    Beta,
}

impl List {
    fn name(self) -> &'static str {
        match self {
            List::RMax => "arm.r_max",
            List::Gamma => "gains.gamma",
            List::Upsilon => "gains.upsilon",
            List::Phi => "gains.phi",
            List::InitialR => "initial.r",
        }
    }

    fn get(self, scenario: &mut Scenario) -> &mut Vec<f64> {
        match self {
            List::RMax => &mut scenario.arm.r_max,
            List::Gamma => &mut scenario.gains.gamma,
            List::Upsilon => &mut scenario.gains.upsilon,
            List::Phi => &mut scenario.gains.phi,
            List::InitialR => &mut scenario.initial.r,
        }
    }
}

/// A parsed field path: which number (or numbers) of a [`Scenario`] an axis sets.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldPath {
    text: String,
    place: Place,
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// `name` or `name[index]`.
fn segment(text: &str) -> Result<(&str, Option<usize>), String> {
    let Some((name, rest)) = text.split_once('[') else {
        return Ok((text, None));
    };
    let index = rest
        .strip_suffix(']')
        .ok_or_else(|| format!("`{text}` lacks its closing `]`"))?;
    let index = index
        .parse()
        .map_err(|_| format!("`{index}` is not an index (a whole number from 0)"))?;
    Ok((name, Some(index)))
}

impl FieldPath {
    /// Parses `section.field`, `section.field[k]` or `obstacles[i].field`.
    pub fn parse(text: &str) -> Result<FieldPath, PathError> {
        let unknown = |reason: String| PathError::Unknown {
            path: text.to_string(),
            reason,
        };
        let (head, field) = text
            .split_once('.')
            .ok_or_else(|| unknown(format!("expected `section.field`, one of {KNOWN_PATHS}")))?;
        let (section, section_index) = segment(head.trim()).map_err(unknown)?;
        let (field, index) = segment(field.trim()).map_err(unknown)?;
        let scalar = |place: Place| match index {
            None => Ok(place),
            Some(_) => Err(unknown(format!(
                "`{section}.{field}` is a number, not a list"
            ))),
        };
        let place = match (section, section_index, field) {
            ("obstacles", Some(i), _) => {
                let field = match field {
                    "ox" => ObstacleField::Ox,
                    "oy" => ObstacleField::Oy,
                    "ro" => ObstacleField::Ro,
                    "beta" => ObstacleField::Beta,
                    _ => return Err(unknown("an obstacle has ox, oy, ro and beta".into())),
                };
                scalar(Place::Obstacle(i, field))?
            }
            ("obstacles", None, _) => {
                return Err(unknown(
                    "give the obstacle's index: obstacles[i].field".into(),
                ));
            }
            ("waypoints", Some(i), _) => {
                let field = match field {
                    "a" => WaypointField::A,
                    "b" => WaypointField::B,
                    "radius" => WaypointField::Radius,
                    _ => return Err(unknown("a waypoint has a, b and radius".into())),
                };
                scalar(Place::Waypoint(i, field))?
            }
            ("waypoints", None, _) => {
                return Err(unknown(
                    "give the waypoint's index: waypoints[i].field".into(),
                ));
            }
            (_, Some(_), _) => return Err(unknown(format!("`{section}` is not a list"))),
            ("arm", None, "base") => scalar(Place::Base)?,
            ("arm", None, "r_max") => Place::List(List::RMax, index),
            ("gains", None, "alpha") => scalar(Place::Alpha)?,
            ("gains", None, "mu") => scalar(Place::Mu)?,
            ("gains", None, "gamma") => Place::List(List::Gamma, index),
            ("gains", None, "upsilon") => Place::List(List::Upsilon, index),
            ("gains", None, "phi") => Place::List(List::Phi, index),
            ("target", None, "a") => scalar(Place::TargetA)?,
            ("target", None, "b") => scalar(Place::TargetB)?,
            ("target", None, "radius") => scalar(Place::TargetRadius)?,
            ("initial", None, "theta") => scalar(Place::Theta)?,
            ("initial", None, "r") => Place::List(List::InitialR, index),
            _ => return Err(unknown(format!("the known fields are {KNOWN_PATHS}"))),
        };
        Ok(FieldPath {
            text: text.to_string(),
            place,
        })
    }

    /// The path as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Whether the two paths set a number in common: the same field, or a whole list and one of
    /// its entries (`gains.gamma` and `gains.gamma[0]`), however the text is spaced.
    pub fn overlaps(&self, other: &FieldPath) -> bool {
        match (&self.place, &other.place) {
            (Place::List(a, i), Place::List(b, j)) => {
                a == b && (i.is_none() || j.is_none() || i == j)
            }
            (a, b) => a == b,
        }
    }

    /// Sets the field to `value` in `scenario`; an error if an index is past the end of its list.
    /// The value is not checked here: [`Scenario::validate`] does that, naming the field.
    pub fn set(&self, scenario: &mut Scenario, value: f64) -> Result<(), PathError> {
        let out_of_range =
            |index: usize, list: &'static str, len: usize| PathError::IndexOutOfRange {
                path: self.text.clone(),
                index,
                list,
                len,
            };
        let slot = match self.place {
            Place::Base => &mut scenario.arm.base,
            Place::Alpha => &mut scenario.gains.alpha,
            Place::Mu => &mut scenario.gains.mu,
            Place::TargetA => &mut scenario.target.a,
            Place::TargetB => &mut scenario.target.b,
            Place::TargetRadius => &mut scenario.target.radius,
            Place::Theta => &mut scenario.initial.theta,
            Place::List(list, None) => {
                list.get(scenario).iter_mut().for_each(|x| *x = value);
                return Ok(());
            }
            Place::List(list, Some(k)) => {
                let entries = list.get(scenario);
                let len = entries.len();
                entries
                    .get_mut(k)
                    .ok_or_else(|| out_of_range(k, list.name(), len))?
            }
            Place::Obstacle(i, field) => {
                let len = scenario.obstacles.len();
                let obstacle = scenario
                    .obstacles
                    .get_mut(i)
                    .ok_or_else(|| out_of_range(i, "obstacles", len))?;
                match field {
                    ObstacleField::Ox => &mut obstacle.ox,
                    ObstacleField::Oy => &mut obstacle.oy,
                    ObstacleField::Ro => &mut obstacle.ro,
                    ObstacleField::Beta => &mut obstacle.beta,
                }
            }
            Place::Waypoint(i, field) => {
                let len = scenario.waypoints.len();
                let waypoint = scenario
                    .waypoints
                    .get_mut(i)
                    .ok_or_else(|| out_of_range(i, "waypoints", len))?;
                match field {
                    WaypointField::A => &mut waypoint.a,
                    WaypointField::B => &mut waypoint.b,
                    WaypointField::Radius => &mut waypoint.radius,
                }
            }
        };
        *slot = value;
        Ok(())
    }

    /// Whether this path sets the target's x (`Some(true)`) or y (`Some(false)`) coordinate.
    pub fn target_coordinate(&self) -> Option<bool> {
        match self.place {
            Place::TargetA => Some(true),
            Place::TargetB => Some(false),
            _ => None,
        }
    }
}

/// Sets the field at `path` of `scenario` to `value`: [`FieldPath::parse`] then
/// [`FieldPath::set`].
///
/// ```
/// let mut scenario = lbcs::builtin("paper-rp3").unwrap();
/// lbcs::sweep::set(&mut scenario, "gains.phi[1]", 3e-4)?;
/// assert_eq!(scenario.gains.phi, [2e-4, 3e-4, 2e-4]);
/// let error = lbcs::sweep::set(&mut scenario, "obstacles[4].ox", 1.0).unwrap_err();
/// assert!(error.to_string().contains("obstacles[4].ox"));
/// # Ok::<(), lbcs::sweep::PathError>(())
/// ```
pub fn set(scenario: &mut Scenario, path: &str, value: f64) -> Result<(), PathError> {
    FieldPath::parse(path)?.set(scenario, value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_known_path_sets_its_field() {
        let mut s = crate::builtin("paper-rp3").unwrap();
        for (path, value) in [
            ("arm.base", 3.0),
            ("arm.r_max[2]", 2.0),
            ("target.a", 1.5),
            ("target.b", 2.5),
            ("target.radius", 0.2),
            ("gains.alpha", 0.7),
            ("gains.mu", 0.01),
            ("gains.gamma", 5e-4),
            ("gains.upsilon[0]", 6e-4),
            ("obstacles[0].oy", 3.0),
            ("obstacles[0].beta", 0.02),
            ("initial.theta", 0.25),
            ("initial.r[1]", 0.9),
        ] {
            set(&mut s, path, value).unwrap();
        }
        assert_eq!((s.arm.base, s.arm.r_max[2]), (3.0, 2.0));
        assert_eq!((s.target.a, s.target.b, s.target.radius), (1.5, 2.5, 0.2));
        assert_eq!((s.gains.alpha, s.gains.mu), (0.7, 0.01));
        assert_eq!(s.gains.gamma, [5e-4; 3]);
        assert_eq!(s.gains.upsilon, [6e-4, 4e-4, 4e-4]);
        assert_eq!((s.obstacles[0].oy, s.obstacles[0].beta), (3.0, 0.02));
        assert_eq!((s.initial.theta, s.initial.r[1]), (0.25, 0.9));
    }

    #[test]
    fn bad_paths_name_the_path_and_the_reason() {
        for (path, reason) in [
            ("target.c", "known fields"),
            ("target", "section.field"),
            ("gains.mu[0]", "a number, not a list"),
            ("obstacles.ox", "index"),
            ("obstacles[x].ox", "not an index"),
            ("obstacles[0].r", "ox, oy, ro and beta"),
            ("arm[0].base", "not a list"),
            ("gains.phi[1", "closing"),
        ] {
            let error = FieldPath::parse(path).unwrap_err().to_string();
            assert!(error.contains(path) && error.contains(reason), "{error}");
        }
        let mut s = crate::builtin("paper-rp3").unwrap();
        let error = set(&mut s, "gains.phi[3]", 1.0).unwrap_err();
        assert_eq!(
            error.to_string(),
            "`gains.phi[3]`: index 3 is out of range (gains.phi has 3 entries)"
        );
    }
}
