//! `exp` and `ln` that the compiler can inline, for the muscle model's
//! inner loop (9 of them per muscle and state).
//!
//! They follow fdlibm's `e_exp.c` and `e_log.c` (as in FreeBSD and musl):
//! the same reductions and the same minimax polynomials, with an error
//! below 1 ulp. They differ from `f64::exp` / `f64::ln` (glibc's, which
//! round almost always correctly) by at most 1 ulp: the tests below check
//! that on many arguments. Unlike the library calls, they need no function
//! call and no special-case branches on the common path, and they share
//! the constants across calls in a loop.
//!
//! Special values follow `f64`: `exp(NaN) = NaN`, `exp(−∞) = 0`,
//! `exp(+∞) = +∞` (underflow to 0 and overflow to ∞ as for `f64::exp`);
//! `ln` of anything but a positive normal finite number is delegated to
//! `f64::ln`. The `_all` forms take one argument per muscle, so that the
//! compiler can run the lanes side by side (SIMD).

// The algorithms and constants are fdlibm's, whose notice asks to be kept:
//
//   Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
//   Developed at SunPro, a Sun Microsystems, Inc. business.
//   Permission to use, copy, modify, and distribute this
//   software is freely granted, provided that this notice
//   is preserved.
//
// fdlibm's constants, digit for digit as published (more digits than an
// f64 holds).
#![allow(clippy::excessive_precision)]

const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// `1.5 · 2^52`: adding and subtracting it rounds to the nearest integer
/// (for magnitudes below 2^51), and the sum's low mantissa bits hold it.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `e^x`, within 1 ulp of `f64::exp` (fdlibm's algorithm: `x = k ln 2 + r`
/// with `|r| ≤ ln 2 / 2`, then a rational approximation of `e^r`, then
/// `2^k` in two factors so that subnormal results stay correct). Free of
/// branches and of integer operations that SSE2 lacks, so that a loop of
/// them vectorizes.
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    const P1: f64 = 1.666_666_666_666_660_190_37e-1;
    const P2: f64 = -2.777_777_777_701_559_338_42e-3;
    const P3: f64 = 6.613_756_321_437_934_361_17e-5;
    const P4: f64 = -1.653_390_220_546_525_153_90e-6;
    const P5: f64 = 4.138_136_797_057_238_460_39e-8;
    // below −745.2 the result rounds to 0, above 709.9 to ∞; NaN stays NaN
    let x = x.clamp(-745.2, 709.9);
    let t = x * INV_LN2 + ROUND;
    let kf = t - ROUND;
    let hi = x - kf * LN2_HI;
    let lo = kf * LN2_LO;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // k ∈ [−1075, 1025]; kb = k + 2048 > 0; 2^k = 2^k1 · 2^k2 with
    // k1 = ⌊k / 2⌋ and k2 = k − k1, both factors normal
    let kb = t.to_bits().wrapping_sub(ROUND.to_bits()).wrapping_add(2048);
    let k1b = kb >> 1; // k1 + 1024
    let e1 = k1b.wrapping_sub(1); // k1 + 1023
    let e2 = kb.wrapping_sub(k1b).wrapping_sub(1); // k2 + 1023
    y * f64::from_bits(e1 << 52) * f64::from_bits(e2 << 52)
}

/// `ln x`, within 1 ulp of `f64::ln` (fdlibm's algorithm: `x = 2^k (1 + f)`
/// with `1 + f ∈ [√2/2, √2)`, then a minimax polynomial in
/// `s = f / (2 + f)`), for positive normal finite `x`; anything else gives
/// an unspecified number (see [`ln_all`]). Free of branches, so that a loop
/// of them vectorizes.
#[inline(always)]
fn ln_normal(x: f64) -> f64 {
    const LG1: f64 = 6.666_666_666_666_735_130e-1;
    const LG2: f64 = 3.999_999_999_940_941_908e-1;
    const LG3: f64 = 2.857_142_874_366_239_149e-1;
    const LG4: f64 = 2.222_219_843_214_978_396e-1;
    const LG5: f64 = 1.818_357_216_161_805_012e-1;
    const LG6: f64 = 1.531_383_769_920_937_332e-1;
    const LG7: f64 = 1.479_819_860_511_658_591e-1;
    /// `2^52`: `from_bits(TWO52.to_bits() | n) − 2^52 = n` for `n < 2^52`.
    const TWO52: f64 = 4_503_599_627_370_496.0;
    let bits = x.to_bits();
    // move the exponent so that the mantissa lands in [√2/2, √2)
    let hx = (bits >> 32).wrapping_add(0x3ff0_0000 - 0x3fe6_a09e);
    let k = f64::from_bits(TWO52.to_bits() | (hx >> 20)) - (TWO52 + 1023.0);
    let hm = (hx & 0x000f_ffff) + 0x3fe6_a09e;
    let m = f64::from_bits((hm << 32) | (bits & 0xffff_ffff));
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

/// `ln x`, within 1 ulp of `f64::ln`; arguments other than positive
/// normal finite numbers go to `f64::ln`.
#[cfg(test)]
fn ln(x: f64) -> f64 {
    ln_all([x])[0]
}

/// `e^x` of every lane (see [`exp`]).
#[inline(always)]
pub(crate) fn exp_all<const L: usize>(mut x: [f64; L]) -> [f64; L] {
    for v in &mut x {
        *v = exp(*v);
    }
    x
}

/// `ln x` of every lane, within 1 ulp of `f64::ln`; lanes that are not
/// positive normal finite numbers (0, subnormal, negative, ∞, NaN) go to
/// `f64::ln`.
#[inline(always)]
pub(crate) fn ln_all<const L: usize>(x: [f64; L]) -> [f64; L] {
    let normal = |v: f64| (f64::MIN_POSITIVE..f64::INFINITY).contains(&v);
    let mut out = x;
    for v in &mut out {
        *v = ln_normal(*v);
    }
    // every lane tested (no early exit), so that the test vectorizes too
    let all_normal = x.iter().fold(true, |ok, v| {
        ok & (*v >= f64::MIN_POSITIVE) & (*v < f64::INFINITY)
    });
    if !all_normal {
        for (o, v) in out.iter_mut().zip(x) {
            if !normal(v) {
                *o = v.ln();
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{exp, ln};

    /// Distance in ulps between two finite numbers of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64).abs_diff(b.to_bits() as i64)
    }

    /// Seeded uniform numbers in [0, 1).
    fn uniform(n: usize, mut state: u64) -> impl Iterator<Item = f64> {
        (0..n).map(move |_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        })
    }

    #[test]
    fn exp_is_within_one_ulp_of_std() {
        let mut args: Vec<f64> = uniform(200_000, 7).map(|u| -40.0 + 80.0 * u).collect();
        args.extend(uniform(100_000, 8).map(|u| -1.0 + 2.0 * u));
        args.extend(uniform(100_000, 9).map(|u| -745.0 + 1454.7 * u));
        args.extend(uniform(10_000, 10).map(|u| -1e-12 + 2e-12 * u));
        args.extend([0.0, -0.0, 1.0, -1.0, 709.78, -708.3, -744.4, -745.1]);
        for x in args {
            let (got, want) = (exp(x), x.exp());
            assert!(ulps(got, want) <= 1, "exp({x:e}) = {got:e}, std {want:e}");
        }
    }

    #[test]
    fn exp_special_values() {
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(-1000.0), 0.0);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn ln_is_within_one_ulp_of_std() {
        let mut args: Vec<f64> = uniform(200_000, 11).map(|u| 2.0 * u).collect();
        args.extend(uniform(100_000, 12).map(|u| 0.5 + u));
        args.extend(uniform(100_000, 13).map(|u| (-700.0 + 1400.0 * u).exp()));
        args.extend(uniform(10_000, 14).map(|u| 1.0 + 1e-9 * (u - 0.5)));
        args.extend([1.0, 2.0, 0.5, f64::MIN_POSITIVE, f64::MAX, 1e-310]);
        for x in args.into_iter().filter(|x| *x > 0.0) {
            let (got, want) = (ln(x), x.ln());
            assert!(ulps(got, want) <= 1, "ln({x:e}) = {got:e}, std {want:e}");
        }
    }

    #[test]
    fn ln_special_values() {
        assert!(ln(f64::NAN).is_nan());
        assert!(ln(-1.0).is_nan());
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert_eq!(ln(1.0), 0.0);
    }
}
