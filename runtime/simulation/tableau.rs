//! The explicit Runge–Kutta tableaux of the two integrators, and DP's error and dense-output weights.

// Butcher tableaux, as the stages after the first: row `s` gives the weights of `k_0..k_s` for the
// argument of stage `s + 1`. Both are used FSAL: the last row is the solution, and its stage is
// `f(y_1)`, the next step's first stage.

/// Classical RK4, with `f(y_1)` as a fifth (FSAL) stage.
pub(super) const RK4: &[&[f64]] = &[
    &[0.5],
    &[0.0, 0.5],
    &[0.0, 0.0, 1.0],
    &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
];

/// Where classical RK4 stops being stable on the negative real axis: `|R(z)| ≤ 1` for
/// `z ∈ [−2.785, 0]` (`R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`, whose boundary crossing is at
/// −2.78529). A linear mode of rate `λ` decays under steps `h` only while `h·λ` is within it.
pub(super) const RK4_STABILITY: f64 = 2.785;

/// Dormand–Prince 5(4).
pub(super) const DP: &[&[f64]] = &[
    &[1.0 / 5.0],
    &[3.0 / 40.0, 9.0 / 40.0],
    &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
    &[
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
    ],
    &[
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
    &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];

/// DP: 5th- minus 4th-order weights, for the error estimate.
pub(super) const DP_ERROR: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// DP: the weights of Hairer's 4th-order dense output (`contd5`).
pub(super) const DP_DENSE: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];
