//! The discrete algebraic Riccati equation (DARE)
//!
//! ```text
//! X = A^T X A - A^T X B (R + B^T X B)^-1 B^T X A + Q
//! ```
//!
//! for its stabilising solution, by the structure-preserving doubling algorithm (Chu, Fan, Lin &
//! Wang 2004): with `A_0 = A`, `G_0 = B R^-1 B^T`, `H_0 = Q` and `W = I + G_k H_k`,
//!
//! ```text
//! A_k+1 = A_k W^-1 A_k,   G_k+1 = G_k + A_k W^-1 G_k A_k^T,   H_k+1 = H_k + A_k^T H_k W^-1 A_k,
//! ```
//!
//! H_k converges quadratically to X when (A, B) is stabilisable and (A, Q) detectable; where it
//! does not, or the solution does not stabilise `A - B K`, the error says so.

use nalgebra::DMatrix;

/// Why a Riccati equation has no stabilising solution here.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// The matrices do not fit together (A n x n, B n x m, Q n x n, R m x m).
    #[error("the Riccati equation's matrices do not fit: A {a:?}, B {b:?}, Q {q:?}, R {r:?}")]
    Dimensions { a: (usize, usize), b: (usize, usize), q: (usize, usize), r: (usize, usize) },
    /// R (the input weight) is not symmetric positive definite.
    #[error("the input weight R is not positive definite")]
    InputWeight,
    /// A matrix holds NaN or an infinity.
    #[error("the Riccati equation's matrices are not finite")]
    NonFinite,
    /// The doubling did not converge: (A, B) is not stabilisable or (A, Q) not detectable.
    #[error("no stabilising solution: the doubling did not converge in {iterations} iterations (an unstabilisable or undetectable model)")]
    NoConvergence { iterations: usize },
    /// The solution leaves an eigenvalue of `A - B K` on or outside the unit circle.
    #[error("no stabilising solution: A - B K keeps an eigenvalue of modulus {modulus:.6}")]
    NotStabilising { modulus: f64 },
}

/// Iteration limit of the doubling (quadratic convergence: a converging run needs about 10-20).
const MAX_DOUBLINGS: usize = 100;

/// The stabilising solution X of the DARE and the gain `K = (R + B^T X B)^-1 B^T X A`
/// (`u = -K x` minimises `sum x^T Q x + u^T R u` for `x+ = A x + B u`).
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), RiccatiError> {
    let (n, m) = (a.nrows(), b.ncols());
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(RiccatiError::Dimensions { a: a.shape(), b: b.shape(), q: q.shape(), r: r.shape() });
    }
    if [a, b, q, r].iter().any(|x| x.iter().any(|v| !v.is_finite())) {
        return Err(RiccatiError::NonFinite);
    }
    let r_chol = (0.5 * (r + r.transpose())).cholesky().ok_or(RiccatiError::InputWeight)?;
    let mut ak = a.clone();
    let mut gk = b * r_chol.solve(&b.transpose());
    let mut hk = 0.5 * (q + q.transpose());
    let eye = DMatrix::<f64>::identity(n, n);
    let mut converged = false;
    for _ in 0..MAX_DOUBLINGS {
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        let (Some(w_a), Some(w_g)) = (lu.solve(&ak), lu.solve(&(&gk * ak.transpose()))) else {
            return Err(RiccatiError::NoConvergence { iterations: 0 });
        };
        let h_next = &hk + ak.transpose() * &hk * &w_a;
        let g_next = &gk + &ak * w_g;
        let a_next = &ak * w_a;
        let change = (&h_next - &hk).amax();
        hk = 0.5 * (&h_next + h_next.transpose());
        gk = 0.5 * (&g_next + g_next.transpose());
        ak = a_next;
        if hk.iter().any(|v| !v.is_finite()) {
            break;
        }
        if change <= 1e-14 * hk.amax().max(f64::MIN_POSITIVE) {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(RiccatiError::NoConvergence { iterations: MAX_DOUBLINGS });
    }
    let btx = b.transpose() * &hk;
    let k = (r + &btx * b).lu().solve(&(&btx * a)).ok_or(RiccatiError::NoConvergence { iterations: MAX_DOUBLINGS })?;
    let modulus = (a - b * &k).complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
    if modulus.is_nan() || modulus >= 1.0 {
        return Err(RiccatiError::NotStabilising { modulus });
    }
    Ok((hk, k))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scalar DARE has the closed form `x = (c + sqrt(c^2 + 4 g q)) / (2 g)`, `c = a^2 - 1 + g q`,
    /// g = b^2 / r (the positive root of `g x^2 - c x - q = 0`).
    #[test]
    fn the_scalar_equation_has_its_closed_form() {
        for (a, b, q, r) in [(1.2, 1.0, 1.0, 1.0), (0.5, 2.0, 3.0, 0.1), (-3.0, 0.5, 0.01, 10.0), (1.0, 1.0, 1.0, 1.0)] {
            let (x, k) = solve_dare(
                &DMatrix::from_element(1, 1, a),
                &DMatrix::from_element(1, 1, b),
                &DMatrix::from_element(1, 1, q),
                &DMatrix::from_element(1, 1, r),
            )
            .unwrap();
            let g = b * b / r;
            let c = a * a - 1.0 + g * q;
            let want = (c + (c * c + 4.0 * g * q).sqrt()) / (2.0 * g);
            assert!((x[(0, 0)] - want).abs() <= 1e-12 * want, "a = {a}: {} against {want}", x[(0, 0)]);
            assert!((k[(0, 0)] - b * x[(0, 0)] * a / (r + b * b * x[(0, 0)])).abs() < 1e-12);
        }
    }

    #[test]
    fn the_solution_satisfies_the_equation_and_stabilises() {
        // A discretised double integrator with an unstable mode.
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.1, 0.0, 0.0, 1.0, 0.1, 0.02, 0.0, 1.05]);
        let b = DMatrix::from_row_slice(3, 2, &[0.0, 0.005, 0.1, 0.0, 0.0, 0.1]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[10.0, 1.0, 0.1]));
        let r = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.2, 2.0]);
        let (x, k) = solve_dare(&a, &b, &q, &r).unwrap();
        let btx = b.transpose() * &x;
        let residual = a.transpose() * &x * &a - a.transpose() * &x * &b * (&r + &btx * &b).try_inverse().unwrap() * &btx * &a + &q - &x;
        assert!(residual.amax() <= 1e-10 * x.amax(), "residual {:e}", residual.amax());
        assert!((&x - x.transpose()).amax() < 1e-12 && x.clone().cholesky().is_some(), "symmetric positive definite");
        assert!((a - &b * k).complex_eigenvalues().iter().all(|z| z.norm() < 1.0));
    }

    #[test]
    fn an_unstabilisable_model_is_an_error() {
        // An unstable mode (1.5) that the input does not reach.
        let a = DMatrix::from_row_slice(2, 2, &[1.5, 0.0, 0.0, 0.5]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let e = solve_dare(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap_err();
        assert!(matches!(e, RiccatiError::NoConvergence { .. } | RiccatiError::NotStabilising { .. }), "{e}");
        let bad_r =
            solve_dare(&a, &DMatrix::from_row_slice(2, 1, &[1.0, 1.0]), &DMatrix::identity(2, 2), &DMatrix::from_element(1, 1, -1.0));
        assert_eq!(bad_r.unwrap_err(), RiccatiError::InputWeight);
        let nan = solve_dare(&DMatrix::from_element(2, 2, f64::NAN), &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1));
        assert_eq!(nan.unwrap_err(), RiccatiError::NonFinite);
    }
}
