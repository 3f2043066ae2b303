//! Dynamics: the Gram/cumulative reformulation against the paper's nested integrals, energy
//! conservation, the flow-jump impulse, the cubic model, and the paper's limit cycles.

use std::f64::consts::PI;

use magpipe::model::basis;
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::{SimConfig, Simulation};
use magpipe::solver::Method;

/// Fine uniform grid on [0, 1] with cumulative trapezoid integrals (error O(h^2) ~ 1e-10).
struct Grid {
    x: Vec<f64>,
    h: f64,
}

impl Grid {
    fn new(n: usize) -> Grid {
        Grid { x: (0..=n).map(|k| k as f64 / n as f64).collect(), h: 1.0 / n as f64 }
    }
    /// Int_0^x f.
    fn cum(&self, f: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; f.len()];
        for k in 1..f.len() {
            out[k] = out[k - 1] + 0.5 * self.h * (f[k - 1] + f[k]);
        }
        out
    }
    /// Int_x^1 f.
    fn tail(&self, f: &[f64]) -> Vec<f64> {
        let c = self.cum(f);
        let total = *c.last().unwrap();
        c.iter().map(|v| total - v).collect()
    }
    fn int(&self, f: &[f64]) -> f64 {
        *self.cum(f).last().unwrap()
    }
}

fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x * y).collect()
}

/// The paper's literal nested forms (eq. 21, 32a, 32b plus the dv/dtau term), on a fine grid.
fn nested_forms(params: &Params, q: &[f64], p: &[f64], l: &Loads) -> (Vec<Vec<f64>>, Vec<f64>) {
    let g = Grid::new(40_000);
    let n = q.len();
    let phi: Vec<Vec<f64>> = (1..=n).map(|r| g.x.iter().map(|&x| basis::phi(r, x)).collect()).collect();
    let th: Vec<f64> = (0..g.x.len()).map(|k| (0..n).map(|i| phi[i][k] * q[i]).sum()).collect();
    let w: Vec<f64> = (0..g.x.len()).map(|k| (0..n).map(|i| phi[i][k] * p[i]).sum()).collect();
    let s: Vec<f64> = th.iter().map(|t| t.sin()).collect();
    let c: Vec<f64> = th.iter().map(|t| t.cos()).collect();
    let th1: f64 = (0..n).map(|i| q[i] * basis::phi_at_tip(i + 1)).sum();
    let mut m = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            let inner_s = g.tail(&g.cum(&mul(&phi[j], &s)));
            let inner_c = g.tail(&g.cum(&mul(&phi[j], &c)));
            m[i][j] = g.int(&mul(&phi[i], &mul(&s, &inner_s))) + g.int(&mul(&phi[i], &mul(&c, &inner_c)));
        }
    }
    let w2c = g.tail(&g.cum(&mul(&mul(&w, &w), &c)));
    let w2s = g.tail(&g.cum(&mul(&mul(&w, &w), &s)));
    let ws_tail = g.tail(&mul(&w, &s));
    let wc_tail = g.tail(&mul(&w, &c));
    let sb = params.beta.sqrt();
    let nvec = (0..n)
        .map(|i| {
            let lam2 = basis::lambda(i + 1).powi(2);
            let centrifugal = g.int(&mul(&phi[i], &mul(&s, &w2c))) - g.int(&mul(&phi[i], &mul(&c, &w2s)));
            let coriolis =
                2.0 * l.v * sb * g.int(&mul(&phi[i], &(0..g.x.len()).map(|k| s[k] * ws_tail[k] + c[k] * wc_tail[k]).collect::<Vec<_>>()));
            // sqrt(beta) dv/dtau Int_xi^1 sin(th(s) - th(xi)) ds, written as in eq. 21 (four terms).
            let sin_tail = g.tail(&s);
            let cos_tail = g.tail(&c);
            let jerk =
                sb * l.v_rate * g.int(&mul(&phi[i], &(0..g.x.len()).map(|k| -s[k] * cos_tail[k] + c[k] * sin_tail[k]).collect::<Vec<_>>()));
            // -Int phi_i th'' - mu Int phi_i th_t'' with th'' = sum phi_j'' q_j = -sum lambda_j^2 phi_j q_j.
            let th_xx: Vec<f64> = (0..g.x.len())
                .map(|k| -(0..n).map(|j| basis::lambda(j + 1).powi(2) * phi[j][k] * (q[j] + params.mu * p[j])).sum::<f64>())
                .collect();
            let bending = -g.int(&mul(&phi[i], &th_xx));
            let _ = lam2;
            let stat: Vec<f64> = (0..g.x.len())
                .map(|k| {
                    let x = g.x[k];
                    l.p * params.chi(x.min(1.0 - 1e-12)) * (th[k] - l.alpha).sin()
                        + params.gamma * (1.0 - x) * s[k]
                        + l.v * l.v * (th1 - th[k]).sin()
                })
                .collect();
            centrifugal + coriolis + jerk + bending + g.int(&mul(&phi[i], &stat))
        })
        .collect();
    (m, nvec)
}

/// Each reformulated integral of docs/model.md (Gram mass matrix M12, single-integral forces M14)
/// equals the paper's nested form to a relative 1e-7 (the grid's own error is ~1e-9). S = 1 and S = 2
/// (the grid's chi jump is resolved to one cell, so S = 2 gets 1e-4 on the magnetic term).
#[test]
fn reformulated_integrals_match_the_nested_forms() {
    for (s, tol) in [(1u32, 1e-7), (2, 2e-4)] {
        let params = Params { segments: s, ..Params::PAPER };
        let mut model = Model::new(params, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
        let q = [0.9, -0.3, 0.15];
        let p = [1.5, -2.0, 0.7];
        let loads = Loads { v: 7.0, v_rate: 3.0, p: 10.0, alpha: PI / 3.0, ..Loads::default() };
        let (m_ref, n_ref) = nested_forms(&params, &q, &p, &loads);
        let m = model.mass_matrix(&q).unwrap();
        let nv = model.generalized_forces(&q, &p, &loads).unwrap();
        let mscale = m.amax();
        for i in 0..3 {
            for j in 0..3 {
                assert!((m[(i, j)] - m_ref[i][j]).abs() < 1e-7 * mscale, "M[{i}][{j}]: {} vs {}", m[(i, j)], m_ref[i][j]);
            }
        }
        let nscale = nv.amax();
        for i in 0..3 {
            assert!((nv[i] - n_ref[i]).abs() < tol * nscale, "S={s} N[{i}]: {} vs {}", nv[i], n_ref[i]);
        }
    }
}

/// With mu = 0 and v = 0 the mechanical energy is conserved by a converged integration to 1e-8
/// over tau = 20 (DOPRI5 at rtol 1e-12), from a large-deflection start in a field.
#[test]
fn energy_is_conserved_without_damping_and_flow() {
    let params = Params { mu: 0.0, ..Params::PAPER };
    let cfg = SimConfig { params, method: Method::Dopri5 { rtol: 1e-12, atol: 1e-14 }, ..Default::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(0.0, 5.0, 1.0, false).unwrap();
    sim.set_coordinates(&[1.2, -0.2, 0.05], &[0.0, 1.0, 0.0]).unwrap();
    let loads = sim.state().loads;
    let e0 = {
        let (q, p) = (sim.q().to_vec(), sim.p().to_vec());
        sim.model().energy(&q, &p, &loads).unwrap()
    };
    let mut drift: f64 = 0.0;
    for _ in 0..40 {
        sim.advance(0.5).unwrap();
        let (q, p) = (sim.q().to_vec(), sim.p().to_vec());
        drift = drift.max((sim.model().energy(&q, &p, &loads).unwrap() - e0).abs());
    }
    assert!(e0 > 1.0, "a non-trivial energy: {e0}");
    assert!(drift < 1e-8, "energy drift {drift:.2e} of E = {e0}");
}

/// The impulse of a jump of v (M dp = -sqrt(beta) dv g) is the limit of a fast ramp: ramping v by
/// dv over eps gives the same momentum change to O(eps).
#[test]
fn flow_jump_is_the_limit_of_a_fast_ramp() {
    let cfg = SimConfig { method: Method::Dopri5 { rtol: 1e-11, atol: 1e-13 }, ..Default::default() };
    let start = [0.6, -0.1, 0.02];
    let mut jump = Simulation::new(cfg).unwrap();
    jump.set_loads(2.0, 10.0, 1.0, false).unwrap();
    jump.set_coordinates(&start, &[0.0; 3]).unwrap();
    jump.set_loads(5.0, 10.0, 1.0, true).unwrap();
    let p_jump = jump.p().to_vec();
    assert!(p_jump.iter().any(|p| p.abs() > 1e-2), "the jump must move the pipe: {p_jump:?}");
    let mut errs = vec![];
    for eps in [1e-3, 1e-4] {
        let mut ramp = Simulation::new(cfg).unwrap();
        ramp.set_loads(2.0, 10.0, 1.0, false).unwrap();
        ramp.set_coordinates(&start, &[0.0; 3]).unwrap();
        ramp.set_flow_rate(3.0 / eps).unwrap();
        ramp.advance(eps).unwrap();
        assert!((ramp.state().loads.v - 5.0).abs() < 1e-9);
        errs.push(ramp.p().iter().zip(&p_jump).fold(0.0f64, |a, (x, y)| a.max((x - y).abs())));
    }
    assert!(errs[1] < 0.2 * errs[0] && errs[1] < 1e-2, "ramp -> jump errors {errs:?}");
}

/// The cubic-Taylor model agrees with the exact one to fifth order at small amplitude: the
/// difference of the accelerations shrinks ~ amp^5 relative to amp (fitted factor >= 2^3.5 per halving).
#[test]
fn cubic_model_is_a_third_order_truncation() {
    let mut exact = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
    let mut cubic = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Cubic).unwrap();
    let loads = Loads { v: 6.0, v_rate: 2.0, p: 4.0, alpha: 0.0, ..Loads::default() };
    let mut diffs = vec![];
    for amp in [0.2, 0.1, 0.05] {
        let q = [amp, -0.5 * amp, 0.2 * amp];
        let p = [2.0 * amp, amp, -amp];
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        exact.acceleration(&q, &p, &loads, &mut a).unwrap();
        cubic.acceleration(&q, &p, &loads, &mut b).unwrap();
        diffs.push(a.iter().zip(&b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())));
    }
    let r1 = diffs[0] / diffs[1];
    let r2 = diffs[1] / diffs[2];
    assert!(r1 > 2f64.powf(3.5) && r2 > 2f64.powf(3.5), "halving ratios {r1:.1}, {r2:.1} (expect ~32): {diffs:?}");
}

/// Run the paper's limit cycle (P = 10, alpha = pi/3, v = 10, mu = 5e-3, N = 3) and return the
/// range of eta1 over tau in [150, 250].
fn limit_cycle_range(segments: u32) -> (f64, f64) {
    let cfg = SimConfig {
        params: Params { segments, ..Params::PAPER },
        method: Method::Dopri5 { rtol: 1e-8, atol: 1e-10 },
        ..Default::default()
    };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(10.0, 10.0, PI / 3.0, false).unwrap();
    sim.set_coordinates(&[0.01, 0.0, 0.0], &[0.0; 3]).unwrap();
    sim.advance(150.0).unwrap();
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for _ in 0..10_000 {
        sim.advance(0.01).unwrap();
        let e = sim.tip().unwrap().eta1;
        lo = lo.min(e);
        hi = hi.max(e);
    }
    (lo, hi)
}

/// Paper Fig. 12a: eta1 spans [-0.54, 0.56] for S = 1 (tolerance 0.01).
#[test]
fn limit_cycle_range_single_segment() {
    let (lo, hi) = limit_cycle_range(1);
    assert!((lo + 0.54).abs() <= 0.01 && (hi - 0.56).abs() <= 0.01, "eta1 in [{lo}, {hi}]");
}

/// Paper Fig. 12b: eta1 spans [-0.20, 0.72] for S = 2 (tolerance 0.01).
#[test]
fn limit_cycle_range_two_segments() {
    let (lo, hi) = limit_cycle_range(2);
    assert!((lo + 0.20).abs() <= 0.01 && (hi - 0.72).abs() <= 0.01, "eta1 in [{lo}, {hi}]");
}
