//! `sin_cos` as straight-line, inlinable code: the generator option `Trig::Polynomial`.
//!
//! `f64::sin_cos` is a call into the C library. It is accurate, but it is opaque to the optimiser:
//! nothing in a kernel can be scheduled across it, and at small `n` the whole call waits on it. Here
//! the argument is reduced to `r ∈ [−π/4, π/4]` by Cody–Waite with a three-part `π/2`, and `sin r`,
//! `cos r` are fdlibm's minimax polynomials (`k_sin.c`, `k_cos.c`, as in musl), so the result is
//! within a few ulp of the correctly rounded one (property tests check it against `f64::sin_cos`).
//! The quarter turn `k` is read from a table, not by branches, and returned beside `cos r` and
//! `sin r` ([`quarter_turn`], a [`QuarterTurn`]): the kernels apply it for `cos θ`, `sin θ`, and
//! evaluate the obstacle terms in its frame, where they start from `cos r`, `sin r`. Arguments
//! outside [`POLYNOMIAL_RANGE`] (and NaN, ±∞) go to `f64::sin_cos`, the one branch, and a
//! predictable one.

#![allow(
    clippy::excessive_precision,
    reason = "fdlibm's constants, digit for digit as published; a test checks their bits"
)]

use core::f64::consts::FRAC_2_PI;

use lbcs_model::{QuarterTurn, Scalar};

/// `|x|` up to which [`sin_cos`] evaluates its polynomials; beyond it, `f64::sin_cos`.
///
/// The polynomials read `r` without the reduction's last part, `k·PIO2_2T ≤ 2^12·2.1e-21`, which
/// moves `sin r − r` and `cos r` by less than 6e-18 here, under 0.05 ulp; only `sin`'s linear term,
/// alone where `r` is small, takes it. (Beyond `|k| = 2^12` the error grows with `k`.)
pub const POLYNOMIAL_RANGE: f64 = 4096.0 * core::f64::consts::FRAC_PI_2; // 2^12·π/2

/// `1.5·2^52`: adding it rounds to an integer, which lands in the low mantissa bits.
const TO_INTEGER: f64 = 6_755_399_441_055_744.0;

/// `π/2 = PIO2_1 + PIO2_2 + PIO2_2T` to about 2^-119 (fdlibm `e_rem_pio2.c`). The first two have
/// 33 significant bits, so `k·PIO2_1` and `k·PIO2_2` are exact for `|k| < 2^20`; the tail matters
/// next to the multiples of π/2, where `r` is small (without it `cos(π/2)` is a relative 1e-10
/// off).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;

/// `sin r ≈ r + r³·(S1 + r²·(S2 + … ))` on `[−π/4, π/4]` (fdlibm `k_sin.c`).
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

/// `cos r ≈ 1 − r²/2 + r⁴·(C1 + r²·(C2 + … ))` on `[−π/4, π/4]` (fdlibm `k_cos.c`).
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`, within 2 ulp of `f64::sin_cos`, inlined into its caller. (`sin(−0)` is `+0`.)
#[inline(always)]
#[must_use]
pub fn sin_cos(x: f64) -> (f64, f64) {
    quarter_turn(x).sin_cos()
}

/// `x` as a quarter turn and a residual, whose [`QuarterTurn::sin_cos`] is [`sin_cos`]`(x)`: the
/// kernels evaluate obstacle terms in the quarter turn's frame, from `cos r` and `sin r` before the
/// turn is applied (see [`QuarterTurn`]). Beyond [`POLYNOMIAL_RANGE`], no quarter turn and the
/// library's `sin_cos` as the residual's.
#[inline(always)]
#[must_use]
pub fn quarter_turn(x: f64) -> QuarterTurn<f64> {
    if x.abs() <= POLYNOMIAL_RANGE {
        polynomial_quarter_turn(x)
    } else {
        library_quarter_turn(x)
    }
}

/// `(sin x, cos x)` in single precision, computed in single precision: a microcontroller's FPU
/// (Cortex-M4F, M33) has no double precision, where every f64 operation is a library call.
/// `|x| ≤` [`POLYNOMIAL_RANGE_F32`] is reduced by a three-part `π/2` and evaluated by Cephes'
/// `sinf`/`cosf` polynomials: within 2 f32 ulp of `max(|value|, 1/16)` of the exact result (1.54
/// measured; relative to the value itself it is coarser next to the zeros, where the reduction's
/// absolute error shows), which property tests check against `f64::sin_cos`. Beyond, [`sin_cos`]
/// in f64, rounded once (within 1 ulp): on a unit without double precision that is software
/// f64, tens of times the cost of a call, so a controller keeps its `θ` wrapped.
#[inline(always)]
#[must_use]
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    quarter_turn_f32(x).sin_cos()
}

/// [`quarter_turn`] in single precision: its [`QuarterTurn::sin_cos`] is [`sin_cos_f32`]`(x)`.
#[inline(always)]
#[must_use]
pub fn quarter_turn_f32(x: f32) -> QuarterTurn<f32> {
    if x.abs() <= POLYNOMIAL_RANGE_F32 {
        polynomial_quarter_turn_f32(x)
    } else {
        wide_quarter_turn_f32(x)
    }
}

/// [`quarter_turn_f32`] beyond [`POLYNOMIAL_RANGE_F32`] (and NaN, ±∞): [`sin_cos`] in f64,
/// rounded once, with no quarter turn. Out of line, so that the f64 arithmetic stays out of the
/// single-precision kernels.
#[cold]
#[inline(never)]
fn wide_quarter_turn_f32(x: f32) -> QuarterTurn<f32> {
    let (sin, cos) = sin_cos(f64::from(x));
    QuarterTurn::none(cos as f32, sin as f32)
}

/// `|x|` up to which [`sin_cos_f32`] reduces in single precision: `k·PIO2_1F` and `k·PIO2_2F`
/// are exact for `|k| < 2^12`, here `|k| ≤ 2^11`.
pub const POLYNOMIAL_RANGE_F32: f32 = 2048.0 * core::f32::consts::FRAC_PI_2;

/// `1.5·2^23`: adding it rounds an f32 to an integer, which lands in the low mantissa bits.
const TO_INTEGER_F32: f32 = 12_582_912.0;

/// `π/2 = PIO2_1F + PIO2_2F + PIO2_3F` to 2⁻⁴⁹; the first two have 8 and 12 significant bits.
const PIO2_1F: f32 = 1.570_312_5;
const PIO2_2F: f32 = 4.837_513e-4;
const PIO2_3F: f32 = 7.549_79e-8;

/// Cephes `sinf`: `sin r ≈ r + r³·(S1F + r²·(S2F + r²·S3F))` on `[−π/4, π/4]`.
const S1F: f32 = -1.666_665_5e-1;
const S2F: f32 = 8.332_161e-3;
const S3F: f32 = -1.951_529_6e-4;

/// Cephes `cosf`: `cos r ≈ 1 − r²/2 + r⁴·(C1F + r²·(C2F + r²·C3F))` on `[−π/4, π/4]`.
const C1F: f32 = 4.166_664_6e-2;
const C2F: f32 = -1.388_731_6e-3;
const C3F: f32 = 2.443_315_7e-5;

/// The reduction and the polynomials in f32, for `|x| ≤ POLYNOMIAL_RANGE_F32`. No branch.
#[inline(always)]
fn polynomial_quarter_turn_f32(x: f32) -> QuarterTurn<f32> {
    let shifted = x * core::f32::consts::FRAC_2_PI + TO_INTEGER_F32;
    let k = shifted - TO_INTEGER_F32;
    let r = ((x - k * PIO2_1F) - k * PIO2_2F) - k * PIO2_3F;
    let z = r * r;
    let sin_r = r + r * z * (S1F + z * (S2F + z * S3F));
    let cos_r = (1.0 - 0.5 * z) + z * z * (C1F + z * (C2F + z * C3F));
    f32::quarter(shifted).with_residual(cos_r, sin_r)
}

#[cold]
#[inline(never)]
fn library_quarter_turn(x: f64) -> QuarterTurn<f64> {
    let (sin, cos) = x.sin_cos();
    QuarterTurn::none(cos, sin)
}

/// The lane-by-lane part of [`polynomial_quarter_turn`] (and of the f32 form): the quarter turn
/// read from the bits, which the shared arithmetic cannot express, from [`QUARTER_TURNS`].
pub(crate) trait Quadrant: Scalar {
    /// `(cos kπ/2, sin kπ/2)` for the `k mod 4` held in the low bits of
    /// `shifted = x·2/π + 1.5·2^52` (`1.5·2^23` in f32).
    fn quarter(shifted: Self) -> Quarter<Self>;
}

/// A quarter turn's `(cos kπ/2, sin kπ/2)`, before its residual is known.
pub(crate) struct Quarter<S>(pub(crate) S, pub(crate) S);

impl<S: Scalar> Quarter<S> {
    /// The quarter turn with the residual's cosine and sine.
    #[inline(always)]
    fn with_residual(self, cos_r: S, sin_r: S) -> QuarterTurn<S> {
        let Quarter(cos_k, sin_k) = self;
        QuarterTurn {
            cos_k,
            sin_k,
            cos_r,
            sin_r,
        }
    }
}

impl Quadrant for f64 {
    #[inline(always)]
    fn quarter(shifted: f64) -> Quarter<f64> {
        let [cos_k, sin_k] = QUARTER_TURNS[(shifted.to_bits() & 3) as usize];
        Quarter(cos_k, sin_k)
    }
}

impl Quadrant for f32 {
    #[inline(always)]
    fn quarter(shifted: f32) -> Quarter<f32> {
        let [cos_k, sin_k] = QUARTER_TURNS_F32[(shifted.to_bits() & 3) as usize];
        Quarter(cos_k, sin_k)
    }
}

/// [`QUARTER_TURNS`] in single precision.
const QUARTER_TURNS_F32: [[f32; 2]; 4] = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];

/// `(cos kπ/2, sin kπ/2)` for `k mod 4`: with them, [`QuarterTurn::sin_cos`] gives `(s, c)`,
/// `(c, −s)`, `(−s, −c)` or `(−c, s)` from the residual's `(s, c)`, to the bit (a product by `±1`
/// or `0` and a sum with `±0` are exact), from one table load and no branch.
const QUARTER_TURNS: [[f64; 2]; 4] = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];

/// The reduction and the polynomials, for `|x| ≤ POLYNOMIAL_RANGE` (the caller checks). One
/// definition for one state (`f64`) and for lanes of states ([`crate::batch::Lanes`], where the
/// arithmetic vectorises), so both give the same bits. No branch.
#[inline(always)]
pub(crate) fn polynomial_quarter_turn<S: Quadrant>(x: S) -> QuarterTurn<S> {
    let c = S::constant;
    let shifted = x * c(FRAC_2_PI) + c(TO_INTEGER);
    let k = shifted - c(TO_INTEGER);
    // `r = head − tail`. The polynomials start from `head`, two subtractions after `k` rather
    // than four; `tail` goes into `sin r`'s linear term only, where it is the leading error
    // ([`POLYNOMIAL_RANGE`] bounds the rest).
    let head = (x - k * c(PIO2_1)) - k * c(PIO2_2);
    let tail = k * c(PIO2_2T);

    // Both polynomials in Estrin's form, in `z = head²` and `w = z²`: pairs `a + z·b` side by
    // side, each times its power of `z` (with the leading `head³` or `z²` folded in). The longest
    // chain from `head` is five products and three sums, against nine operations in fdlibm's
    // split form.
    let z = head * head;
    let w = z * z;
    let r3 = z * head;
    let r3_w = r3 * w;
    let sin_tail =
        (r3 * (c(S1) + z * c(S2)) + r3_w * (c(S3) + z * c(S4))) + (r3_w * w) * (c(S5) + z * c(S6));
    let sin_r = (head - tail) + sin_tail;
    let w2 = w * w;
    let cos_tail =
        (w * (c(C1) + z * c(C2)) + w2 * (c(C3) + z * c(C4))) + (w2 * w) * (c(C5) + z * c(C6));
    let half_z = c(0.5) * z;
    let one_minus = c(1.0) - half_z;
    let cos_r = one_minus + (((c(1.0) - one_minus) - half_z) + cos_tail);
    S::quarter(shifted).with_residual(cos_r, sin_r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The single-precision constants: Cephes' coefficients and the split of `π/2`, bit for bit.
    #[test]
    fn single_precision_constants_have_their_bits() {
        let expected: [(f32, u32); 9] = [
            (PIO2_1F, 0x3FC9_0000),
            (PIO2_2F, 0x39FD_A000),
            (PIO2_3F, 0x33A2_2169),
            (S1F, 0xBE2A_AAA3),
            (S2F, 0x3C08_839E),
            (S3F, 0xB94C_A1F9),
            (C1F, 0x3D2A_AAA5),
            (C2F, 0xBAB6_061A),
            (C3F, 0x37CC_F5CE),
        ];
        for (index, (value, bits)) in expected.into_iter().enumerate() {
            assert_eq!(value.to_bits(), bits, "constant {index}");
        }
    }

    /// The constants are fdlibm's, whose sources give each one's bits in hex as well.
    #[test]
    fn constants_have_fdlibms_bits() {
        let expected: [(f64, u64); 15] = [
            (PIO2_1, 0x3FF9_21FB_5440_0000),
            (PIO2_2, 0x3DD0_B461_1A60_0000),
            (PIO2_2T, 0x3BA3_198A_2E03_7073),
            (S1, 0xBFC5_5555_5555_5549),
            (S2, 0x3F81_1111_1110_F8A6),
            (S3, 0xBF2A_01A0_19C1_61D5),
            (S4, 0x3EC7_1DE3_57B1_FE7D),
            (S5, 0xBE5A_E5E6_8A2B_9CEB),
            (S6, 0x3DE5_D93A_5ACF_D57C),
            (C1, 0x3FA5_5555_5555_554C),
            (C2, 0xBF56_C16C_16C1_5177),
            (C3, 0x3EFA_01A0_19CB_1590),
            (C4, 0xBE92_7E4F_809C_52AD),
            (C5, 0x3E21_EE9E_BDB4_B1C4),
            (C6, 0xBDA8_FAE9_BE88_38D4),
        ];
        for (index, (value, bits)) in expected.into_iter().enumerate() {
            assert_eq!(value.to_bits(), bits, "constant {index}");
        }
    }
}
