//! What a fixed-size [`Controller`](crate::Controller) is made of, without the standard library:
//! its scalar ([`Precision`]: `f64` or `f32`), where it keeps its obstacles ([`ObstacleStorage`])
//! and the allocation-free check of its numbers ([`ParameterError`], with the scenario file's
//! field paths).

use core::fmt;

use crate::error::Number;
use crate::kernels::Real;
use crate::{Globals, Link, Model, Obstacle};

/// The scalar a [`Controller`](crate::Controller) computes in: `f64` (the default) or `f32`, for
/// hardware with a single-precision unit. Both run the same generated kernels; the f32 accuracy
/// is derived in the docs of [`Real`]'s `f32` implementation.
pub trait Precision:
    Real + PartialOrd + Into<f64> + Default + fmt::Debug + Send + Sync + 'static
{
    /// The type's name, for error messages.
    const NAME: &'static str;
    /// `0`.
    const ZERO: Self;
    /// `x` rounded to this precision (to nearest; out-of-range values become `±∞` or `0`).
    fn from_f64(x: f64) -> Self;
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
}

impl Precision for f64 {
    const NAME: &'static str = "f64";
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

impl Precision for f32 {
    const NAME: &'static str = "f32";
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

/// Where a [`Controller`](crate::Controller) keeps its obstacles: any owned list that can be
/// built from the model's obstacles without a heap, or with one.
///
/// * `Vec<Obstacle<S>>` (with `std`, the default): any number of obstacles.
/// * `[Obstacle<S>; Q]`: exactly `Q` obstacles, inline in the controller, no allocator needed.
///   This is what firmware uses: the obstacle count is known when it is built, and the controller
///   is then a fixed-size value that can live in a `static` or on the stack.
///
/// Implement it for a fixed-capacity vector (such as `heapless::Vec`) to allow up to `Q`.
#[diagnostic::on_unimplemented(
    message = "`{Self}` cannot hold a controller's obstacles",
    note = "without the `std` feature, name the storage: `Controller<N, S, [Obstacle<S>; Q]>` for Q obstacles"
)]
pub trait ObstacleStorage<S>: AsRef<[Obstacle<S>]> + Sized {
    /// The storage holding `obstacle(0..count)`, or `None` if it cannot hold `count` obstacles.
    fn from_fn(count: usize, obstacle: impl FnMut(usize) -> Obstacle<S>) -> Option<Self>;
}

#[cfg(feature = "std")]
impl<S> ObstacleStorage<S> for Vec<Obstacle<S>> {
    fn from_fn(count: usize, obstacle: impl FnMut(usize) -> Obstacle<S>) -> Option<Self> {
        Some((0..count).map(obstacle).collect())
    }
}

impl<S, const Q: usize> ObstacleStorage<S> for [Obstacle<S>; Q] {
    fn from_fn(count: usize, obstacle: impl FnMut(usize) -> Obstacle<S>) -> Option<Self> {
        (count == Q).then(|| core::array::from_fn(obstacle))
    }
}

/// The default obstacle storage of a [`Controller`](crate::Controller): `Vec<Obstacle<S>>` with
/// `std`.
#[cfg(feature = "std")]
pub type DefaultObstacles<S> = Vec<Obstacle<S>>;

/// The default obstacle storage of a [`Controller`](crate::Controller): without `std` there is no
/// `Vec`, so this placeholder holds nothing and builds no controller; name the storage instead,
/// `Controller<N, S, [Obstacle<S>; Q]>`. (With `std` it is `Vec<Obstacle<S>>`.)
#[cfg(not(feature = "std"))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DefaultObstacles<S>(core::marker::PhantomData<S>);

#[cfg(not(feature = "std"))]
impl<S> AsRef<[Obstacle<S>]> for DefaultObstacles<S> {
    fn as_ref(&self) -> &[Obstacle<S>] {
        &[]
    }
}

/// A number of the model, named by its path in a scenario file: `arm.r_max[2]`, `gains.mu`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// The path without the index: `arm.r_max`, `obstacles.ro` (printed `obstacles[i].ro`).
    pub name: &'static str,
    /// The link's or obstacle's index, for per-link and per-obstacle numbers.
    pub index: Option<usize>,
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.index, self.name.split_once('.')) {
            (None, _) => f.write_str(self.name),
            (Some(i), Some(("obstacles", rest))) => write!(f, "obstacles[{i}].{rest}"),
            (Some(i), _) => write!(f, "{}[{i}]", self.name),
        }
    }
}

/// Why the numbers of a model cannot make a controller, found without allocating: each variant
/// names the field and the reason. [`ScenarioError`](crate::ScenarioError) (with `std`) carries
/// the same diagnoses.
///
/// ```
/// use lbcs::{Controller, Coverage, Globals, Link, Model, ParameterError};
///
/// let links = [Link { r_max: 1.0, gamma: 0.01, upsilon: 1e-60 }; 3];
/// let globals = Globals { base: 0.5, alpha: 0.5, a: 1.2, b: 1.2 };
/// let model = Model { links: &links, globals: &globals, obstacles: &[], coverage: Coverage::WholeArm };
/// // 1e-60 is a valid f64 gain, but rounds to 0 in f32.
/// let error = Controller::<3, f32, [_; 0]>::from_parameters(&model, 1.0, &[1.0; 3]).unwrap_err();
/// assert!(matches!(error, ParameterError::NotRepresentable { .. }));
/// assert_eq!(error.to_string(), "gains.upsilon[0] = 1e-60 is not representable in f32: it rounds to 0e0");
/// ```
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParameterError {
    /// A number is NaN or infinite.
    #[error("{field} = {value} is not a finite number")]
    NotFinite {
        /// The field.
        field: Field,
        /// Its value.
        value: f64,
    },
    /// A length, radius or gain is zero or negative.
    #[error("{field} = {} must be positive", Number(*.value))]
    NotPositive {
        /// The field.
        field: Field,
        /// Its value.
        value: f64,
    },
    /// A valid f64 number that the controller's precision cannot hold: it overflows to `±∞`, or
    /// a positive number rounds to `0`.
    #[error("{field} = {value:e} is not representable in {precision}: it rounds to {rounded:e}")]
    NotRepresentable {
        /// The field.
        field: Field,
        /// Its f64 value.
        value: f64,
        /// The controller's precision.
        precision: &'static str,
        /// What it rounds to.
        rounded: f64,
    },
    /// The model has no links.
    #[error("arm.r_max is empty: the arm has no prismatic links (n = 0); it needs at least one")]
    NoLinks,
    /// The model, or `φ`, has another number of links than the controller.
    #[error("{field} has {got} entries, but this controller is built for n = {expected} links")]
    LinkCount {
        /// `arm.r_max` (the model's links) or `gains.phi`.
        field: &'static str,
        /// Entries given.
        got: usize,
        /// The controller's `N`.
        expected: usize,
    },
    /// The obstacle storage cannot hold the model's obstacles.
    #[error("obstacles: {got} obstacles do not fit the controller's storage `{storage}`")]
    ObstacleCount {
        /// The model's obstacles.
        got: usize,
        /// The storage type.
        storage: &'static str,
    },
}

/// Whether a number must be positive, or only finite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sign {
    Positive,
    Any,
}

/// Every number of the model and the gains, with its field and whether it must be positive, in
/// the validator's order: the one list of what is checked, for [`ParameterError`] and the
/// scenario validator alike.
pub(crate) fn visit_numbers(
    model: &Model<'_>,
    mu: f64,
    phi: &[f64],
    mut visit: impl FnMut(Field, f64, Sign),
) {
    let field = |name, index| Field { name, index };
    let g = model.globals;
    let mut positive = |name, index, value| visit(field(name, index), value, Sign::Positive);
    positive("arm.base", None, g.base);
    for (k, link) in model.links.iter().enumerate() {
        positive("arm.r_max", Some(k), link.r_max);
    }
    positive("gains.alpha", None, g.alpha);
    positive("gains.mu", None, mu);
    for (k, link) in model.links.iter().enumerate() {
        positive("gains.gamma", Some(k), link.gamma);
        positive("gains.upsilon", Some(k), link.upsilon);
    }
    for (k, &phi) in phi.iter().enumerate() {
        positive("gains.phi", Some(k), phi);
    }
    for (i, o) in model.obstacles.iter().enumerate() {
        positive("obstacles.ro", Some(i), o.ro);
        positive("obstacles.beta", Some(i), o.beta);
    }
    let mut finite = |name, index, value| visit(field(name, index), value, Sign::Any);
    finite("target.a", None, g.a);
    finite("target.b", None, g.b);
    for (i, o) in model.obstacles.iter().enumerate() {
        finite("obstacles.ox", Some(i), o.ox);
        finite("obstacles.oy", Some(i), o.oy);
    }
}

/// The first problem with one number, in f64 and then rounded to `S`.
fn number_error<S: Precision>(field: Field, value: f64, sign: Sign) -> Option<ParameterError> {
    if !value.is_finite() {
        return Some(ParameterError::NotFinite { field, value });
    }
    if sign == Sign::Positive && !(value > 0.0) {
        return Some(ParameterError::NotPositive { field, value });
    }
    let rounded = S::from_f64(value);
    let lost = !rounded.is_finite() || (sign == Sign::Positive && !(rounded > S::ZERO));
    lost.then(|| ParameterError::NotRepresentable {
        field,
        value,
        precision: S::NAME,
        rounded: rounded.into(),
    })
}

/// The model's numbers rounded to `S`, for `N` links, with the obstacles in `O`: the parts of a
/// fixed-size controller, or the first number that is invalid or lost in `S`.
#[allow(clippy::type_complexity)]
pub(crate) fn convert<const N: usize, S: Precision, O: ObstacleStorage<S>>(
    model: &Model<'_>,
    mu: f64,
    phi: &[f64],
) -> Result<([Link<S>; N], Globals<S>, O, S, [S; N]), ParameterError> {
    if model.links.is_empty() {
        return Err(ParameterError::NoLinks);
    }
    let count = |field, got| ParameterError::LinkCount {
        field,
        got,
        expected: N,
    };
    let links = <&[Link<f64>; N]>::try_from(model.links)
        .map_err(|_| count("arm.r_max", model.links.len()))?;
    let phi = <&[f64; N]>::try_from(phi).map_err(|_| count("gains.phi", phi.len()))?;
    let mut first = None;
    visit_numbers(model, mu, phi, |field, value, sign| {
        if first.is_none() {
            first = number_error::<S>(field, value, sign);
        }
    });
    if let Some(error) = first {
        return Err(error);
    }
    let to = S::from_f64;
    let obstacles = O::from_fn(model.obstacles.len(), |i| {
        model.obstacles.get(i).map_or(
            Obstacle {
                ox: S::ZERO,
                oy: S::ZERO,
                ro: S::ZERO,
                beta: S::ZERO,
            },
            |o| o.map(to),
        )
    })
    .ok_or(ParameterError::ObstacleCount {
        got: model.obstacles.len(),
        storage: core::any::type_name::<O>(),
    })?;
    let links = links.map(|l| l.map(to));
    let phi = phi.map(to);
    Ok((links, model.globals.map(to), obstacles, to(mu), phi))
}
