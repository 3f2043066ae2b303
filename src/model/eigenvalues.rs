//! Eigenvalues of a small real square matrix (the state matrix M22 of the linear stability
//! problem): Householder reduction to upper Hessenberg form, then the double-shift QR iteration
//! on it, eigenvalues only, no Schur vectors. The algorithm is LAPACK's `dgehd2` followed by
//! `dlahqr` (Francis double shifts, the Ahues-Tisseur deflation test, exceptional shifts every
//! 10 iterations without deflation, at most 30 iterations per eigenvalue) and `dlanv2` for each
//! 2 x 2 block. Column-major storage, overwritten in place; no allocation up to 64 x 64.

use nalgebra::Complex;

/// The unit roundoff times the base (LAPACK's `dlamch('P')`).
const ULP: f64 = f64::EPSILON;

/// The smallest normal number (LAPACK's `dlamch('S')`).
const SAFE_MIN: f64 = f64::MIN_POSITIVE;

/// Why the eigenvalues could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EigenvalueError {
    /// An entry of the matrix is NaN or infinite.
    NonFinite,
    /// The QR iteration did not converge within its iteration limit.
    NoConvergence,
}

/// The eigenvalues of the n x n column-major matrix `a` (destroyed: it holds the quasi-triangular
/// form afterwards) into `out` (length n), in the order the iteration deflates them; complex
/// pairs adjacent, the one with positive imaginary part first.
pub fn eigenvalues_in_place(a: &mut [f64], n: usize, out: &mut [Complex<f64>]) -> Result<(), EigenvalueError> {
    assert!(a.len() >= n * n && out.len() >= n, "eigenvalues_in_place: buffers too short");
    if a[..n * n].iter().any(|x| !x.is_finite()) {
        return Err(EigenvalueError::NonFinite);
    }
    hessenberg(a, n);
    hessenberg_qr(a, n, out)
}

/// `a[(i, j)]` of a column-major matrix with n rows.
#[inline(always)]
fn at(n: usize, i: usize, j: usize) -> usize {
    i + j * n
}

/// A Householder reflector `I - tau v v^T`, `v = [1, x]`, with `(I - tau v v^T) [alpha; x] =
/// [beta; 0]` (LAPACK's `dlarfg`): returns (beta, tau) and overwrites x with v's tail.
fn reflector(alpha: f64, x: &mut [f64]) -> (f64, f64) {
    // The norms by sums of squares where these can neither overflow nor underflow, else by
    // hypot (LAPACK's scaled dnrm2 and dlapy2).
    const SAFE_SQUARES: std::ops::Range<f64> = 1e-280..1e280;
    let squares: f64 = x.iter().map(|v| v * v).sum();
    if squares == 0.0 && x.iter().all(|v| *v == 0.0) {
        return (alpha, 0.0);
    }
    let total = alpha * alpha + squares;
    let norm = if SAFE_SQUARES.contains(&squares) && SAFE_SQUARES.contains(&total) {
        total.sqrt()
    } else {
        alpha.hypot(x.iter().fold(0.0f64, |s, v| s.hypot(*v)))
    };
    let beta = -norm.copysign(alpha);
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for v in x.iter_mut() {
        *v *= scale;
    }
    (beta, tau)
}

/// Reduce `a` to upper Hessenberg form by Householder similarity transforms (`dgehd2`; the
/// reflectors are not kept). Scratch for the reflector and a row product on the stack up to
/// n = 64 (N = 32).
fn hessenberg(a: &mut [f64], n: usize) {
    let mut stack = [0.0f64; 128];
    let mut heap = Vec::new();
    let scratch: &mut [f64] = if 2 * n <= stack.len() {
        &mut stack[..2 * n]
    } else {
        heap.resize(2 * n, 0.0);
        &mut heap
    };
    let (v, w) = scratch.split_at_mut(n);
    for k in 0..n.saturating_sub(2) {
        // The reflector of the column below the subdiagonal: v = [1, x], rows k + 1..n.
        let len = n - k - 1;
        let v = &mut v[..len];
        for (i, x) in v.iter_mut().enumerate().skip(1) {
            *x = a[at(n, k + 1 + i, k)];
        }
        let (beta, tau) = reflector(a[at(n, k + 1, k)], &mut v[1..]);
        v[0] = 1.0;
        a[at(n, k + 1, k)] = beta;
        for i in k + 2..n {
            a[at(n, i, k)] = 0.0;
        }
        if tau == 0.0 {
            continue;
        }
        // From the left on rows k + 1..n, columns k + 1..n.
        for j in k + 1..n {
            let col = &mut a[at(n, k + 1, j)..at(n, n - 1, j) + 1];
            let s: f64 = col.iter().zip(v.iter()).map(|(x, y)| x * y).sum::<f64>() * tau;
            for (x, y) in col.iter_mut().zip(v.iter()) {
                *x -= s * y;
            }
        }
        // From the right on every row, columns k + 1..n.
        w.iter_mut().for_each(|x| *x = 0.0);
        for (jj, &y) in v.iter().enumerate() {
            let col = &a[at(n, 0, k + 1 + jj)..at(n, n - 1, k + 1 + jj) + 1];
            for (s, x) in w.iter_mut().zip(col) {
                *s += x * y;
            }
        }
        for (jj, &y) in v.iter().enumerate() {
            let t = tau * y;
            let col = &mut a[at(n, 0, k + 1 + jj)..at(n, n - 1, k + 1 + jj) + 1];
            for (x, s) in col.iter_mut().zip(w.iter()) {
                *x -= s * t;
            }
        }
    }
}

/// The eigenvalues of the upper Hessenberg `h` by the double-shift QR iteration (`dlahqr` with
/// wantt = wantz = false).
fn hessenberg_qr(h: &mut [f64], n: usize, out: &mut [Complex<f64>]) -> Result<(), EigenvalueError> {
    const DAT1: f64 = 0.75;
    const DAT2: f64 = -0.4375;
    const KEXSH: usize = 10;
    if n == 0 {
        return Ok(());
    }
    if n == 1 {
        out[0] = Complex::new(h[0], 0.0);
        return Ok(());
    }
    let idx = |i: usize, j: usize| at(n, i, j);
    // Clear the entries below the subdiagonal (the reduction leaves zeros there already).
    for j in 0..n.saturating_sub(3) {
        h[idx(j + 2, j)] = 0.0;
        h[idx(j + 3, j)] = 0.0;
    }
    if n >= 3 {
        h[idx(n - 1, n - 3)] = 0.0;
    }
    let small = SAFE_MIN * (n as f64 / ULP);
    let it_max = 30 * n.max(10);
    let mut k_defl = 0usize;
    // The active block is rows and columns l..=i (0-based); i counts down as eigenvalues deflate.
    let mut i = n as isize - 1;
    while i >= 0 {
        let iu = i as usize;
        let mut l = 0usize;
        let mut converged = false;
        for _ in 0..=it_max {
            // A negligible subdiagonal entry splits the block at k.
            let mut k = iu;
            while k > l {
                let hkk1 = h[idx(k, k - 1)].abs();
                if hkk1 <= small {
                    break;
                }
                let mut tst = h[idx(k - 1, k - 1)].abs() + h[idx(k, k)].abs();
                if tst == 0.0 {
                    if k >= 2 {
                        tst += h[idx(k - 1, k - 2)].abs();
                    }
                    if k + 1 < n {
                        tst += h[idx(k + 1, k)].abs();
                    }
                }
                if hkk1 <= ULP * tst {
                    let hk1k = h[idx(k - 1, k)].abs();
                    let (ab, ba) = (hkk1.max(hk1k), hkk1.min(hk1k));
                    let d = (h[idx(k - 1, k - 1)] - h[idx(k, k)]).abs();
                    let hkk = h[idx(k, k)].abs();
                    let (aa, bb) = (hkk.max(d), hkk.min(d));
                    let s = aa + ab;
                    if ba * (ab / s) <= small.max(ULP * (bb * (aa / s))) {
                        break;
                    }
                }
                k -= 1;
            }
            l = k;
            if l > 0 {
                h[idx(l, l - 1)] = 0.0;
            }
            if l + 1 >= iu {
                converged = true;
                break;
            }
            k_defl += 1;
            // The shifts: the eigenvalues of the trailing 2 x 2 block, or exceptional ones.
            let (h11, h12, h21, h22) = if k_defl.is_multiple_of(2 * KEXSH) {
                let s = h[idx(iu, iu - 1)].abs() + h[idx(iu - 1, iu - 2)].abs();
                let h11 = DAT1 * s + h[idx(iu, iu)];
                (h11, DAT2 * s, s, h11)
            } else if k_defl.is_multiple_of(KEXSH) {
                let s = h[idx(l + 1, l)].abs() + h[idx(l + 2, l + 1)].abs();
                let h11 = DAT1 * s + h[idx(l, l)];
                (h11, DAT2 * s, s, h11)
            } else {
                (h[idx(iu - 1, iu - 1)], h[idx(iu - 1, iu)], h[idx(iu, iu - 1)], h[idx(iu, iu)])
            };
            let s = h11.abs() + h12.abs() + h21.abs() + h22.abs();
            let (rt1r, rt1i, rt2r, rt2i) = if s == 0.0 {
                (0.0, 0.0, 0.0, 0.0)
            } else {
                let (h11, h12, h21, h22) = (h11 / s, h12 / s, h21 / s, h22 / s);
                let tr = 0.5 * (h11 + h22);
                let det = (h11 - tr) * (h22 - tr) - h12 * h21;
                let rtdisc = det.abs().sqrt();
                if det >= 0.0 {
                    (tr * s, rtdisc * s, tr * s, -rtdisc * s)
                } else {
                    // Real shifts: both set to the one nearer h22.
                    let (a, b) = (tr + rtdisc, tr - rtdisc);
                    let r = if (a - h22).abs() <= (b - h22).abs() { a * s } else { b * s };
                    (r, 0.0, r, 0.0)
                }
            };
            // Two consecutive small subdiagonal entries: where the bulge starts.
            let mut m = iu - 2;
            let mut v = [0.0f64; 3];
            loop {
                let h21s = h[idx(m + 1, m)];
                let hmm = h[idx(m, m)];
                let s = (hmm - rt2r).abs() + rt2i.abs() + h21s.abs();
                let h21s = h21s / s;
                v[0] = h21s * h[idx(m, m + 1)] + (hmm - rt1r) * ((hmm - rt2r) / s) - rt1i * (rt2i / s);
                v[1] = h21s * (hmm + h[idx(m + 1, m + 1)] - rt1r - rt2r);
                v[2] = h21s * h[idx(m + 2, m + 1)];
                let s = v[0].abs() + v[1].abs() + v[2].abs();
                v.iter_mut().for_each(|x| *x /= s);
                if m == l {
                    break;
                }
                let h00 = h[idx(m, m - 1)].abs() * (v[1].abs() + v[2].abs());
                let h01 = v[0].abs() * (h[idx(m - 1, m - 1)].abs() + hmm.abs() + h[idx(m + 1, m + 1)].abs());
                if h00 <= ULP * h01 {
                    break;
                }
                m -= 1;
            }
            // The double-shift QR sweep on rows and columns l..=i (eigenvalues only).
            for k in m..iu {
                let nr = 3.min(iu - k + 1);
                if k > m {
                    for (r, x) in v.iter_mut().enumerate().take(nr) {
                        *x = h[idx(k + r, k - 1)];
                    }
                }
                let (beta, t1) = reflector(v[0], &mut v[1..nr]);
                v[0] = beta;
                if k > m {
                    h[idx(k, k - 1)] = beta;
                    h[idx(k + 1, k - 1)] = 0.0;
                    if k + 2 <= iu {
                        h[idx(k + 2, k - 1)] = 0.0;
                    }
                } else if m > l {
                    // Not -h(k, k-1): that form fails when v[1] and v[2] underflow.
                    h[idx(k, k - 1)] *= 1.0 - t1;
                }
                let v2 = v[1];
                let t2 = t1 * v2;
                // Rows k..k + nr of columns k..=i (contiguous in each column), then columns
                // k..k + nr of rows l..=min(k + 3, i) (one slice per column).
                if nr == 3 {
                    let v3 = v[2];
                    let t3 = t1 * v3;
                    for col in h[k * n..(iu + 1) * n].chunks_exact_mut(n) {
                        let x = &mut col[k..k + 3];
                        let sum = x[0] + v2 * x[1] + v3 * x[2];
                        x[0] -= sum * t1;
                        x[1] -= sum * t2;
                        x[2] -= sum * t3;
                    }
                    let rows = l..(k + 4).min(iu + 1);
                    let (c0, rest) = h[k * n..(k + 3) * n].split_at_mut(n);
                    let (c1, c2) = rest.split_at_mut(n);
                    for ((x0, x1), x2) in c0[rows.clone()].iter_mut().zip(&mut c1[rows.clone()]).zip(&mut c2[rows]) {
                        let sum = *x0 + v2 * *x1 + v3 * *x2;
                        *x0 -= sum * t1;
                        *x1 -= sum * t2;
                        *x2 -= sum * t3;
                    }
                } else {
                    for col in h[k * n..(iu + 1) * n].chunks_exact_mut(n) {
                        let x = &mut col[k..k + 2];
                        let sum = x[0] + v2 * x[1];
                        x[0] -= sum * t1;
                        x[1] -= sum * t2;
                    }
                    let (c0, c1) = h[k * n..(k + 2) * n].split_at_mut(n);
                    for (x0, x1) in c0[l..=iu].iter_mut().zip(&mut c1[l..=iu]) {
                        let sum = *x0 + v2 * *x1;
                        *x0 -= sum * t1;
                        *x1 -= sum * t2;
                    }
                }
            }
        }
        if !converged {
            return Err(EigenvalueError::NoConvergence);
        }
        if l == iu {
            out[iu] = Complex::new(h[idx(iu, iu)], 0.0);
        } else {
            let (a, b) = standard_pair(h[idx(iu - 1, iu - 1)], h[idx(iu - 1, iu)], h[idx(iu, iu - 1)], h[idx(iu, iu)]);
            out[iu - 1] = a;
            out[iu] = b;
        }
        k_defl = 0;
        i = l as isize - 1;
    }
    Ok(())
}

/// The eigenvalues of the 2 x 2 block `[[a, b], [c, d]]` from its standardised Schur form
/// (`dlanv2`): a real pair, or `x + iy, x - iy` with y > 0.
fn standard_pair(mut a: f64, mut b: f64, mut c: f64, mut d: f64) -> (Complex<f64>, Complex<f64>) {
    const MULTPL: f64 = 4.0;
    // LAPACK's safmn2 = base^int(log(safmin / eps) / log(base) / 2) and its reciprocal.
    let safmn2 = 2f64.powi(((SAFE_MIN / ULP).log2() / 2.0) as i32);
    let safmx2 = 1.0 / safmn2;
    if c == 0.0 {
    } else if b == 0.0 {
        // Swap rows and columns.
        std::mem::swap(&mut a, &mut d);
        b = -c;
        c = 0.0;
    } else if a - d == 0.0 && b.signum() != c.signum() {
    } else {
        let temp = a - d;
        let mut p = 0.5 * temp;
        let bcmax = b.abs().max(c.abs());
        let bcmis = b.abs().min(c.abs()) * b.signum() * c.signum();
        let scale = p.abs().max(bcmax);
        let z = (p / scale) * p + (bcmax / scale) * bcmis;
        if z >= MULTPL * ULP {
            // Real eigenvalues.
            let z = p + (scale.sqrt() * z.sqrt()).copysign(p);
            a = d + z;
            d -= (bcmax / z) * bcmis;
            b -= c;
            c = 0.0;
        } else {
            // Complex or nearly equal real eigenvalues: make the diagonal entries equal.
            let mut sigma = b + c;
            let mut temp = temp;
            for _ in 0..=20 {
                let scale = temp.abs().max(sigma.abs());
                if scale >= safmx2 {
                    sigma *= safmn2;
                    temp *= safmn2;
                } else if scale <= safmn2 {
                    sigma *= safmx2;
                    temp *= safmx2;
                } else {
                    break;
                }
            }
            p = 0.5 * temp;
            let tau = sigma.hypot(temp);
            let cs = (0.5 * (1.0 + sigma.abs() / tau)).sqrt();
            let sn = -(p / (tau * cs)) * if sigma >= 0.0 { 1.0 } else { -1.0 };
            let (aa, bb) = (a * cs + b * sn, -a * sn + b * cs);
            let (cc, dd) = (c * cs + d * sn, -c * sn + d * cs);
            a = aa * cs + cc * sn;
            b = bb * cs + dd * sn;
            c = -aa * sn + cc * cs;
            d = -bb * sn + dd * cs;
            let mean = 0.5 * (a + d);
            a = mean;
            d = mean;
            if c != 0.0 {
                if b != 0.0 {
                    if b.signum() == c.signum() {
                        // Real eigenvalues after all.
                        let (sab, sac) = (b.abs().sqrt(), c.abs().sqrt());
                        let p = (sab * sac).copysign(c);
                        a = mean + p;
                        d = mean - p;
                        b -= c;
                        c = 0.0;
                    }
                } else {
                    b = -c;
                    c = 0.0;
                }
            }
        }
    }
    if c == 0.0 {
        (Complex::new(a, 0.0), Complex::new(d, 0.0))
    } else {
        let y = b.abs().sqrt() * c.abs().sqrt();
        (Complex::new(a, y), Complex::new(d, -y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{linalg::Schur, DMatrix};

    /// A deterministic pseudo-random sequence in [-1, 1).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn ours(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, EigenvalueError> {
        let n = m.nrows();
        let mut a = m.as_slice().to_vec();
        let mut out = vec![Complex::new(0.0, 0.0); n];
        eigenvalues_in_place(&mut a, n, &mut out)?;
        Ok(out)
    }

    /// Each eigenvalue of `a` matched to the nearest unused one of `b`: the largest distance.
    fn distance(a: &[Complex<f64>], b: &[Complex<f64>]) -> f64 {
        let mut used = vec![false; b.len()];
        let mut worst = 0.0f64;
        for z in a {
            let (k, d) = b
                .iter()
                .enumerate()
                .filter(|(k, _)| !used[*k])
                .map(|(k, w)| (k, (z - w).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap();
            used[k] = true;
            worst = worst.max(d);
        }
        worst
    }

    /// Random matrices of every size up to 48 (the state matrix of N = 24): the eigenvalues of
    /// nalgebra's real Schur form, to 1e-10 of the matrix's norm (both are backward stable and
    /// these eigenvalues well conditioned); conjugate pairs exact mirror images.
    #[test]
    fn random_matrices_agree_with_the_schur_form() {
        let mut seed = 7u64;
        for n in 1..=48 {
            let m = DMatrix::from_fn(n, n, |_, _| lcg(&mut seed));
            let reference: Vec<Complex<f64>> = Schur::new(m.clone()).complex_eigenvalues().iter().cloned().collect();
            let got = ours(&m).unwrap();
            let d = distance(&got, &reference);
            assert!(d < 1e-10 * m.norm(), "n = {n}: {d:.2e}");
            for pair in got.windows(2) {
                if pair[0].im > 0.0 {
                    assert_eq!(pair[1], pair[0].conj(), "n = {n}");
                }
            }
        }
    }

    /// Known spectra: a companion matrix of prod (x - r_k), the cyclic permutation (eigenvalues
    /// the n-th roots of unity, where the unshifted iteration stalls and the exceptional shifts
    /// are needed), a block of exact complex pairs, the zero and a triangular matrix.
    #[test]
    fn known_spectra() {
        // Companion matrix of (x - 1)(x - 2)(x + 3)(x^2 + 1).
        let roots =
            [Complex::new(1.0, 0.0), Complex::new(2.0, 0.0), Complex::new(-3.0, 0.0), Complex::new(0.0, 1.0), Complex::new(0.0, -1.0)];
        let mut coeffs = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); coeffs.len() + 1];
            for (k, c) in coeffs.iter().enumerate() {
                next[k] += c;
                next[k + 1] -= c * r;
            }
            coeffs = next;
        }
        let n = roots.len();
        let mut comp = DMatrix::zeros(n, n);
        for j in 0..n {
            comp[(0, j)] = -coeffs[j + 1].re;
        }
        for i in 1..n {
            comp[(i, i - 1)] = 1.0;
        }
        assert!(distance(&ours(&comp).unwrap(), &roots) < 1e-12);
        for n in [2usize, 3, 5, 8, 16] {
            let perm = DMatrix::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 });
            let unity: Vec<Complex<f64>> =
                (0..n).map(|k| Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * k as f64 / n as f64)).collect();
            assert!(distance(&ours(&perm).unwrap(), &unity) < 1e-12, "cyclic permutation n = {n}");
        }
        // Block diagonal [[a, b], [-b, a]] blocks, mixed by a fixed orthogonal similarity.
        let mut blocks = DMatrix::zeros(6, 6);
        let pairs = [(-0.5, 3.0), (0.25, 1.0), (-2.0, 0.5)];
        for (k, (a, b)) in pairs.iter().enumerate() {
            blocks[(2 * k, 2 * k)] = *a;
            blocks[(2 * k + 1, 2 * k + 1)] = *a;
            blocks[(2 * k, 2 * k + 1)] = *b;
            blocks[(2 * k + 1, 2 * k)] = -b;
        }
        let mut seed = 3u64;
        let q = DMatrix::from_fn(6, 6, |_, _| lcg(&mut seed)).qr().q();
        let mixed = &q * blocks * q.transpose();
        let expected: Vec<Complex<f64>> = pairs.iter().flat_map(|(a, b)| [Complex::new(*a, *b), Complex::new(*a, -*b)]).collect();
        assert!(distance(&ours(&mixed).unwrap(), &expected) < 1e-12);
        assert!(ours(&DMatrix::zeros(5, 5)).unwrap().iter().all(|z| z.norm() == 0.0));
        let tri = DMatrix::from_fn(4, 4, |i, j| if i <= j { (1 + i + j) as f64 } else { 0.0 });
        let diag: Vec<Complex<f64>> = (0..4).map(|i| Complex::new((1 + 2 * i) as f64, 0.0)).collect();
        assert!(distance(&ours(&tri).unwrap(), &diag) < 1e-12);
    }

    /// NaN or infinite entries are an error, not a loop.
    #[test]
    fn non_finite_entries_are_an_error() {
        let mut m = DMatrix::from_fn(4, 4, |i, j| (i + 2 * j) as f64);
        m[(2, 1)] = f64::NAN;
        assert_eq!(ours(&m), Err(EigenvalueError::NonFinite));
        m[(2, 1)] = f64::INFINITY;
        assert_eq!(ours(&m), Err(EigenvalueError::NonFinite));
    }
}
