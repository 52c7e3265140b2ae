//! The natural logarithm and exponential, written so that a loop over an
//! array of them compiles to SIMD.
//!
//! Every box the tracker predicts is `[left, top, ln w, ln h]`, so each
//! unscented transform takes 26 logarithms, and each track's box sigma
//! points 18 exponentials of log half-axes; libm's `log` and `exp` are a
//! call per value and were a fifth of the tracker's instructions on CMC1.
//! The algorithms and their minimax coefficients are fdlibm's (`e_log.c`,
//! `e_exp.c`; errors below 1 ulp). Here the argument reductions use whole 64-bit words and
//! integers are moved in and out of floats by the `2^52` trick, so nothing
//! needs a branch or a 64-bit integer to float conversion, which SSE2 does
//! not have. Arguments outside the plain range go to libm.

/// `ln 2` split so that `k * LN2_HI` is exact for any exponent `k`.
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
/// fdlibm's minimax coefficients of `R(z) = Lg1 z + ... + Lg7 z^7`.
const LG1: f64 = f64::from_bits(0x3FE5_5555_5555_5593);
const LG2: f64 = f64::from_bits(0x3FD9_9999_9997_FA04);
const LG3: f64 = f64::from_bits(0x3FD2_4924_9422_9359);
const LG4: f64 = f64::from_bits(0x3FCC_71C5_1D8E_78AF);
const LG5: f64 = f64::from_bits(0x3FC7_4664_96CB_03DE);
const LG6: f64 = f64::from_bits(0x3FC3_9A09_D078_C69F);
const LG7: f64 = f64::from_bits(0x3FC2_F112_DF3E_5244);

/// High word of `sqrt(1/2)`'s bit pattern: mantissas from it up are reduced
/// into `[sqrt(1/2), 1)` by one more power of two.
const SQRT_HALF_BITS: u64 = 0x3FE6_A09E_0000_0000;
/// Moves `SQRT_HALF_BITS` to the bit pattern of 1.0, so the exponent field
/// of `bits + SHIFT` is the reduced `k + 1023`.
const SHIFT: u64 = 0x3FF0_0000_0000_0000 - SQRT_HALF_BITS;
const MANTISSA: u64 = (1 << 52) - 1;
/// `2^52`: a float with this exponent holds an integer in its mantissa.
const TWO_52_BITS: u64 = 0x4330_0000_0000_0000;

/// `ln x` for a positive normal finite `x` (anything else gives a
/// meaningless number: check with [`is_plain`] first).
#[inline(always)]
pub fn ln_plain(x: f64) -> f64 {
    let bits = x.to_bits().wrapping_add(SHIFT);
    let biased_k = bits >> 52;
    let k = f64::from_bits(TWO_52_BITS | biased_k) - (f64::from_bits(TWO_52_BITS) + 1023.0);
    let m = f64::from_bits((bits & MANTISSA) + SQRT_HALF_BITS);
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    s * (hfsq + r) + k * LN2_LO - hfsq + f + k * LN2_HI
}

/// Whether [`ln_plain`] is exact to within an ulp at `x`: `x` is positive,
/// normal and finite. One unsigned comparison of the bits (negative numbers
/// and NaNs with the sign set wrap to the top), so a loop of them vectorises.
#[inline(always)]
pub fn is_plain(x: f64) -> bool {
    const LOW: u64 = 0x0010_0000_0000_0000; // f64::MIN_POSITIVE
    const HIGH: u64 = 0x7FF0_0000_0000_0000; // f64::INFINITY
    x.to_bits().wrapping_sub(LOW) < HIGH - LOW
}

/// `ln x`, through [`ln_plain`] where that is exact to an ulp and
/// `f64::ln` elsewhere (zero, negative, subnormal, infinite, NaN).
#[inline]
pub fn ln(x: f64) -> f64 {
    if is_plain(x) {
        ln_plain(x)
    } else {
        x.ln()
    }
}

/// `ln` of every entry, in place; entries that are not positive normal
/// numbers get `f64::ln`'s answer (NaN, -inf, inf).
#[inline]
pub fn ln_in_place<const N: usize>(v: &mut [f64; N]) {
    map_in_place(v, is_plain, ln_plain, f64::ln);
}

/// `plain` of every entry when `in_range` holds for all of them (checked
/// without branching, so both loops vectorise), else `libm` of every entry.
#[inline(always)]
fn map_in_place<const N: usize>(
    v: &mut [f64; N],
    in_range: impl Fn(f64) -> bool,
    plain: impl Fn(f64) -> f64,
    libm: impl Fn(f64) -> f64,
) {
    if v.iter().fold(true, |ok, &x| ok & in_range(x)) {
        v.iter_mut().for_each(|x| *x = plain(*x));
    } else {
        v.iter_mut().for_each(|x| *x = libm(*x));
    }
}

/// fdlibm's minimax coefficients of `exp` on `[-ln2/2, ln2/2]`.
const P1: f64 = f64::from_bits(0x3FC5_5555_5555_553E);
const P2: f64 = f64::from_bits(0xBF66_C16C_16BE_BD93);
const P3: f64 = f64::from_bits(0x3F11_566A_AF25_DE2C);
const P4: f64 = f64::from_bits(0xBEBB_BD41_C5D2_6BF1);
const P5: f64 = f64::from_bits(0x3E66_3769_72BE_A4D0);
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// `1.5 * 2^52`: adding it rounds to an integer held in the low mantissa bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// Beyond this `exp` overflows or goes subnormal, where [`exp_plain`]'s
/// scaling by `2^k` would not be exact.
const EXP_PLAIN_LIMIT: f64 = 700.0;

/// `exp x` for `|x| < 700` (anything else gives a meaningless number: check
/// with [`is_exp_plain`] first). `x = k ln2 + r` with `|r| <= ln2 / 2`, then
/// `exp r` from fdlibm's rational form and the exact scaling by `2^k`.
#[inline(always)]
pub fn exp_plain(x: f64) -> f64 {
    let shifted = x * INV_LN2 + ROUNDER;
    let k = shifted - ROUNDER;
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // The low bits of `shifted` are k; k + 1023 in the exponent field is 2^k.
    let scale = f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52);
    y * scale
}

/// Whether [`exp_plain`] is exact to within an ulp at `x`.
#[inline(always)]
pub fn is_exp_plain(x: f64) -> bool {
    x.abs() < EXP_PLAIN_LIMIT
}

/// `exp x`, through [`exp_plain`] where that is exact to an ulp and
/// `f64::exp` elsewhere.
#[inline]
pub fn exp(x: f64) -> f64 {
    if is_exp_plain(x) {
        exp_plain(x)
    } else {
        x.exp()
    }
}

/// `exp` of every entry, in place (`f64::exp` for all when any is outside
/// [`exp_plain`]'s range).
#[inline]
pub fn exp_in_place<const N: usize>(v: &mut [f64; N]) {
    map_in_place(v, is_exp_plain, exp_plain, f64::exp);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite floats of
    /// the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    fn check(x: f64) {
        let (got, want) = (ln_plain(x), x.ln());
        if want == 0.0 {
            assert_eq!(got, 0.0, "ln({x:e})");
        } else {
            assert!(ulps(got, want) <= 1, "ln({x:e}) = {got:e}, libm {want:e}");
        }
    }

    #[test]
    fn within_an_ulp_of_libm_across_the_range() {
        // A multiplicative walk visits every binade with many mantissas.
        let mut x = f64::MIN_POSITIVE;
        while x < f64::MAX / 1.000_3 {
            check(x);
            x *= 1.000_3;
        }
        check(f64::MAX);
    }

    #[test]
    fn within_an_ulp_of_libm_at_box_sizes() {
        // Pixel widths and heights, densely, including around 1 and the
        // reduction's switch at sqrt(2) times powers of two.
        for i in 1..2_000_000u64 {
            check(i as f64 * 0.005_3);
        }
        for e in -60..60 {
            let t = std::f64::consts::SQRT_2 * 2f64.powi(e);
            for d in -50i64..=50 {
                check(f64::from_bits((t.to_bits() as i64 + d) as u64));
            }
        }
        for d in -1000i64..=1000 {
            check(f64::from_bits((1f64.to_bits() as i64 + d) as u64));
        }
    }

    fn check_exp(x: f64) {
        let (got, want) = (exp_plain(x), x.exp());
        assert!(ulps(got, want) <= 1, "exp({x:e}) = {got:e}, libm {want:e}");
    }

    #[test]
    fn exp_within_an_ulp_of_libm() {
        // Log half-axes and their sigma offsets live in [-5, 5]; the walk
        // also covers the whole plain range and the reduction's switches at
        // odd multiples of ln2 / 2.
        for i in -1_000_000..=1_000_000 {
            check_exp(i as f64 * 5e-6);
        }
        let mut x = 1e-300;
        while x < EXP_PLAIN_LIMIT {
            check_exp(x);
            check_exp(-x);
            x *= 1.000_3;
        }
        for k in -1000..1000 {
            let t = (k as f64 + 0.5) * std::f64::consts::LN_2;
            for d in -20i64..=20 {
                check_exp(f64::from_bits((t.to_bits() as i64 + d) as u64));
            }
        }
        assert_eq!(exp_plain(0.0), 1.0);
        assert_eq!(exp_plain(-0.0), 1.0);
    }

    #[test]
    fn exp_outside_the_plain_range_is_libm() {
        let mut v = [
            1.0,
            710.0,
            -750.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        exp_in_place(&mut v);
        assert_eq!(v[0], 1f64.exp());
        assert_eq!(v[1], f64::INFINITY);
        assert_eq!(v[2], 0.0);
        assert!(v[3].is_nan());
        assert_eq!(v[4], f64::INFINITY);
        assert_eq!(v[5], 0.0);
        assert_eq!(exp(-745.0), (-745f64).exp());
        let mut plain = [0.5, -3.0];
        exp_in_place(&mut plain);
        assert_eq!(plain, [0.5f64.exp(), (-3f64).exp()]);
    }

    #[test]
    fn exact_where_the_answer_is() {
        assert_eq!(ln_plain(1.0), 0.0);
        for k in -1020..1020 {
            let x = 2f64.powi(k);
            assert_eq!(ln_plain(x), x.ln(), "2^{k}");
        }
    }

    #[test]
    fn plain_is_positive_normal_finite() {
        for x in [f64::MIN_POSITIVE, 1.0, 1e300, f64::MAX] {
            assert!(is_plain(x), "{x:e}");
        }
        for x in [
            0.0,
            -0.0,
            -1.0,
            1e-310,
            f64::INFINITY,
            -f64::INFINITY,
            f64::NAN,
            -f64::NAN,
        ] {
            assert!(!is_plain(x), "{x:e}");
        }
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(std::f64::consts::E), 1.0);
    }

    #[test]
    fn special_values_fall_back_to_libm() {
        let mut v = [4.0, 0.0, -1.0, f64::INFINITY, f64::NAN, 1e-310];
        ln_in_place(&mut v);
        assert_eq!(v[0], 4f64.ln());
        assert_eq!(v[1], f64::NEG_INFINITY);
        assert!(v[2].is_nan());
        assert_eq!(v[3], f64::INFINITY);
        assert!(v[4].is_nan());
        assert_eq!(v[5], 1e-310f64.ln());
        let mut plain = [1.5, 300.0, 0.25];
        ln_in_place(&mut plain);
        assert_eq!(plain, [1.5f64.ln(), 300f64.ln(), 0.25f64.ln()]);
    }
}
