//! sin and cos of theta at every quadrature node at once: a branch-free reduction by pi/2 and
//! fdlibm's kernel polynomials, written so that the loop vectorises (one lane a node), with the
//! scalar `libm::sincos` for arguments beyond the reduction's exact range (|x| > 1e6). Within
//! 1 ulp of libm's values, relative to max(|value|, 1/2) (tests below).

/// Largest |x| the three-part Cody-Waite reduction handles exactly (`n * PIO2_1` exact for
/// |n| < 2^20); beyond it the node falls back to `libm::sincos`.
const REDUCTION_LIMIT: f64 = 1.0e6;

/// pi/2 in three parts of 33 bits each (fdlibm's `pio2_1`, `pio2_2`, `pio2_3`).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;

/// fdlibm's `__kernel_sin` coefficients on [-pi/4, pi/4].
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_22e-03;
const S3: f64 = -1.984_126_982_985_794_931_81e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_053_13e-10;

/// fdlibm's `__kernel_cos` coefficients on [-pi/4, pi/4].
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_47e-03;
const C3: f64 = 2.480_158_728_947_672_941_35e-05;
const C4: f64 = -2.755_731_435_139_066_330_75e-07;
const C5: f64 = 2.087_572_321_298_174_827_07e-09;
const C6: f64 = -1.135_964_755_778_819_482_68e-11;

/// `(s[k], c[k]) = (sin x[k], cos x[k])` for every k, in the fastest build the CPU runs
/// ([`super::Kernels`]; the same bits in every build).
pub fn sincos_all(x: &[f64], s: &mut [f64], c: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if super::Kernels::detect() == super::Kernels::Avx {
        // SAFETY: the CPU has AVX (`Kernels::detect`).
        return unsafe { sincos_all_avx(x, s, c) };
    }
    sincos_all_any(x, s, c)
}

/// [`sincos_all`] compiled for AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn sincos_all_avx(x: &[f64], s: &mut [f64], c: &mut [f64]) {
    sincos_all_any(x, s, c)
}

/// The body of [`sincos_all`], inlined into the builds that call it.
#[inline(always)]
pub(crate) fn sincos_all_any(x: &[f64], s: &mut [f64], c: &mut [f64]) {
    let mut far = false;
    for ((&x, s), c) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
        far |= needs_libm(x);
        (*s, *c) = reduced_sincos(x);
    }
    if far {
        for ((&x, s), c) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
            if needs_libm(x) {
                (*s, *c) = libm::sincos(x);
            }
        }
    }
}

/// `(sin x, cos x)` of one argument, the same values as [`sincos_all`] gives.
#[inline(always)]
pub fn sincos_one(x: f64) -> (f64, f64) {
    if needs_libm(x) {
        libm::sincos(x)
    } else {
        reduced_sincos(x)
    }
}

/// x rounded to the nearest integer, ties to even, for |x| < 2^51.
#[inline(always)]
fn round_even(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    (x + SHIFT) - SHIFT
}

/// Whether x is beyond the reduction's range (or not a number).
#[inline(always)]
fn needs_libm(x: f64) -> bool {
    x.is_nan() | (x.abs() > REDUCTION_LIMIT)
}

/// sin and cos of x for |x| <= [`REDUCTION_LIMIT`], without branches.
#[inline(always)]
fn reduced_sincos(x: f64) -> (f64, f64) {
    // Round to nearest (even) by the 1.5 * 2^52 shift: no rounding instruction needed (SSE2).
    let n = round_even(x * std::f64::consts::FRAC_2_PI);
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let z = r * r;
    // __kernel_sin(r, 0, 0) and __kernel_cos(r, 0).
    let v = z * r;
    let ps = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let sr = r + v * (S1 + z * ps);
    let pc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cr = w + (((1.0 - w) - hz) + z * pc);
    // The quadrant n mod 4 in {0, 1, 2, 3}, exactly.
    // floor(n / 4) = round(n / 4 - 3/8) for an integer n (no ties: n / 4 - 3/8 is k -+ 1/8 or k -+ 3/8).
    let quadrant = n - 4.0 * round_even(0.25 * n - 0.375);
    let odd = (quadrant == 1.0) | (quadrant == 3.0);
    let sa = if odd { cr } else { sr };
    let ca = if odd { sr } else { cr };
    let s = if quadrant >= 2.0 { -sa } else { sa };
    let c = if (quadrant == 1.0) | (quadrant == 2.0) { -ca } else { ca };
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        (a - b).abs() / f64::EPSILON / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
    }

    #[test]
    fn within_one_ulp_of_libm_and_exact_at_the_special_points() {
        let mut xs: Vec<f64> = (0..200_001).map(|i| -50.0 + i as f64 * 5e-4).collect();
        xs.extend((1..=40).map(|k| k as f64 * std::f64::consts::FRAC_PI_4));
        xs.extend([0.0, -0.0, 1e-300, 1e-8, 3.0e5, -7.7e5, 1.0e6, 2.5e6, 1e300, f64::NAN, f64::INFINITY]);
        let (mut s, mut c) = (vec![0.0; xs.len()], vec![0.0; xs.len()]);
        sincos_all(&xs, &mut s, &mut c);
        for (k, &x) in xs.iter().enumerate() {
            let (ls, lc) = libm::sincos(x);
            if x.is_nan() || x.is_infinite() {
                assert!(s[k].is_nan() && c[k].is_nan(), "{x}");
                continue;
            }
            // Relative to max(|value|, 1/2): near a zero the absolute error is what counts.
            let es = (s[k] - ls).abs() / f64::EPSILON / ls.abs().max(0.5);
            let ec = (c[k] - lc).abs() / f64::EPSILON / lc.abs().max(0.5);
            assert!(es <= 1.0 && ec <= 1.0, "x = {x}: ({}, {}) against libm ({ls}, {lc})", s[k], c[k]);
            assert!(ulps(s[k] * s[k] + c[k] * c[k], 1.0) <= 4.0, "x = {x}");
        }
        assert_eq!(s[xs.len() - 11].to_bits(), 0.0f64.to_bits());
        assert_eq!(c[xs.len() - 11], 1.0);
    }
}
