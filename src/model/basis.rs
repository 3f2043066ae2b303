//! The Galerkin basis `phi_r(xi) = sin(lambda_r xi)`, `lambda_r = (2r - 1) pi / 2` (paper eq. 24).
//! It satisfies theta(0) = 0 and theta'(1) = 0, with `Int_0^1 phi_i phi_j = delta_ij / 2`.

/// Largest number of Galerkin modes accepted (bounds memory and time per call).
pub const MAX_MODES: usize = 32;

/// `lambda_r = (2r - 1) pi / 2` for the 1-based mode number r (eq. 24).
pub fn lambda(r: usize) -> f64 {
    (2.0 * r as f64 - 1.0) * std::f64::consts::FRAC_PI_2
}

/// `phi_r(xi)` for the 1-based mode number r (eq. 24).
pub fn phi(r: usize, xi: f64) -> f64 {
    (lambda(r) * xi).sin()
}

/// `phi_r(1) = (-1)^(r-1)`.
pub fn phi_at_tip(r: usize) -> f64 {
    if r % 2 == 1 {
        1.0
    } else {
        -1.0
    }
}

/// `phi_r'(xi) = lambda_r cos(lambda_r xi)`.
pub fn phi_slope(r: usize, xi: f64) -> f64 {
    lambda(r) * (lambda(r) * xi).cos()
}
