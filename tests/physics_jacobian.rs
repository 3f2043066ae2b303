//! The analytic Jacobian of the acceleration against central finite differences.

mod common;

use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};

/// da/dq and da/dp equal central differences (step 1e-6) to a relative 1e-6 at large-deflection,
/// fast-moving states with every load on (flow, its rate, field), for S = 1, 2 and N = 3, 6, 12.
#[test]
fn acceleration_jacobian_matches_finite_differences() {
    for (s, n) in [(1u32, 3usize), (2, 3), (1, 6), (1, 12)] {
        let mut m = Model::new(Params { segments: s, ..Params::PAPER }, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
        let q: Vec<f64> = (1..=n).map(|r| 1.1 * if r % 2 == 1 { 1.0 } else { -0.7 } / (r * r) as f64).collect();
        let p: Vec<f64> = (1..=n).map(|r| 3.0 * if r % 3 == 0 { -1.0 } else { 1.0 } / r as f64).collect();
        let loads = Loads { v: 8.0, v_rate: 2.5, p: 10.0, alpha: 1.0, ..Loads::default() };
        common::assert_acceleration_jacobian_matches_differences(&mut m, &q, &p, &loads, &format!("S={s} N={n}"));
    }
    let mut cubic = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Cubic).unwrap();
    assert!(cubic.acceleration_jacobian(&[0.1; 3], &[0.0; 3], &Loads::default()).unwrap().is_none());
}
