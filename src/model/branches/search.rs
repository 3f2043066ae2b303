//! The branch search: every equilibrium at fixed loads that Newton's method, then deflated
//! Newton, find from a set of seeds (the count of stable ones is the FMU's `stable_equilibria`).
//!
//! Strong fields wind the pipe: at |P| = 20 stable equilibria reach 7.5 rad along the first mode (S = 2),
//! hence seeds up to 9 rad there. Beyond [`SEARCH_VERIFIED_P`] the equilibria multiply (with
//! windings of several turns) faster than any seed set keeps up with, and the search misses some
//! that continue from neighbouring loads, so the count is not given there.

use nalgebra::{DMatrix, DVector};

use super::BranchError;
use crate::model::statics::NewtonOptions;
use crate::model::{Loads, Model, ModelError};

/// Iterations of one Newton run, plain or deflated: it converges quadratically once near a root,
/// so a run that has not converged by then is counted as finding none.
const DEFLATED_ITERATIONS: usize = 20;

/// Amplitudes (rad) of the seeds along the first mode, each with both signs.
const FIRST_MODE_AMPLITUDES: [f64; 7] = [0.5, 1.5, 3.0, 4.5, 6.0, 7.5, 9.0];

/// Deflated Newton runs from the first-mode seeds up to this amplitude (rad) only: the far seeds
/// reach their roots by plain Newton (with deflation from them too, the search finds the same
/// roots at the closure check of tests/physics_branches.rs and costs 12 % more).
const DEFLATED_SEEDS_UP_TO: f64 = 3.0;

/// Amplitudes (rad) of the seeds along the second mode, each with both signs.
const SECOND_MODE_AMPLITUDES: [f64; 3] = [0.5, 1.5, 3.0];

/// The largest |P| at which the branch search is verified to find every equilibrium that
/// continues from neighbouring field angles (tests/physics_branches.rs: S = 1..4, v = 0..4,
/// alpha in 2-degree steps); beyond it the count of stable equilibria is unknown.
pub const SEARCH_VERIFIED_P: f64 = 20.0;

/// Whether the stable equilibria at the magnetic load `p` are counted (|P| <= [`SEARCH_VERIFIED_P`]).
pub fn check_countable(p: f64) -> Result<(), BranchError> {
    if p.abs() > SEARCH_VERIFIED_P || p.is_nan() {
        return Err(BranchError::SearchUnverified { p });
    }
    Ok(())
}

impl Model {
    /// How many of the equilibria the branch search finds at the steady `loads` are stable
    /// (the FMU's `stable_equilibria`); an error beyond [`SEARCH_VERIFIED_P`], where the search
    /// is not complete.
    pub fn stable_equilibrium_count(&mut self, loads: &Loads, known: &[Vec<f64>]) -> Result<i32, BranchError> {
        check_countable(loads.p)?;
        Ok(self.equilibria(loads, known)?.iter().filter(|(_, stable)| *stable).count() as i32)
    }

    /// The distinct equilibria at the steady `loads`, each with its stability: Newton's method
    /// (steps capped at 1 rad) from the straight pipe, the `known` ones, their mirror images,
    /// seeds along the first two modes and the mirror image of every root found, then deflated
    /// Newton (Farrell, Birkisson & Funke 2015) from the first-mode seeds that led to a known root.
    pub fn equilibria(&mut self, loads: &Loads, known: &[Vec<f64>]) -> Result<Vec<(Vec<f64>, bool)>, BranchError> {
        let found = self.search(loads, known, false)?;
        let loads = Loads { v_rate: 0.0, ..*loads };
        let mut out = Vec::with_capacity(found.len());
        for q in found {
            let stable = self.is_stable(&q, &loads)?;
            out.push((q, stable));
        }
        Ok(out)
    }

    /// Whether [`Model::equilibria`] finds a stable equilibrium at the steady `loads`: the same
    /// search, stopped at the first stable root.
    pub fn has_stable_equilibrium(&mut self, loads: &Loads, known: &[Vec<f64>]) -> Result<bool, BranchError> {
        Ok(!self.search(loads, known, true)?.is_empty())
    }

    /// The roots of the branch search in the order found; with `first_stable`, only the first
    /// stable root (none if there is none).
    fn search(&mut self, loads: &Loads, known: &[Vec<f64>], first_stable: bool) -> Result<Vec<Vec<f64>>, BranchError> {
        let n = self.modes();
        let loads = Loads { v_rate: 0.0, ..*loads };
        let mut seeds: Vec<Vec<f64>> = vec![vec![0.0; n]];
        for k in known {
            seeds.push(k.clone());
            seeds.push(k.iter().map(|x| -x).collect());
        }
        let mut first_mode_seeds = Vec::new();
        for mode in 0..n.min(2) {
            let amplitudes: &[f64] = if mode == 0 { &FIRST_MODE_AMPLITUDES } else { &SECOND_MODE_AMPLITUDES };
            for &amp in amplitudes {
                for sign in [1.0, -1.0] {
                    let mut s = vec![0.0; n];
                    s[mode] = sign * amp;
                    if mode == 0 && amp <= DEFLATED_SEEDS_UP_TO {
                        first_mode_seeds.push(seeds.len());
                    }
                    seeds.push(s);
                }
            }
        }
        let mut found: Vec<Vec<f64>> = Vec::new();
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-7);
        // First plain Newton from every seed (a few iterations each), then from the mirror images
        // of the roots found (equilibria themselves where alpha is a multiple of pi; elsewhere
        // only starting points); then deflated Newton from the seeds that led to a root already
        // known, to look past it.
        let mut repeated = Vec::new();
        let mut k = 0;
        while k < seeds.len() {
            // (Newton's method with the step capped at 1 rad: deflation with no roots)
            match self.deflated_newton(&loads, &seeds[k], &[])? {
                Some(q) if !found.iter().any(|f| same(f, &q)) => {
                    if first_stable && self.is_stable(&q, &loads)? {
                        return Ok(vec![q]);
                    }
                    let mirror: Vec<f64> = q.iter().map(|x| -x).collect();
                    if !seeds.iter().any(|s| same(s, &mirror)) {
                        seeds.push(mirror);
                    }
                    found.push(q);
                }
                _ => repeated.push(k),
            }
            k += 1;
        }
        // (the seeds along the first mode only: each deflated run costs up to 20 iterations)
        for k in repeated.into_iter().filter(|&k| first_mode_seeds.contains(&k)) {
            if let Some(q) = self.deflated_newton(&loads, &seeds[k], &found)? {
                if !found.iter().any(|f| same(f, &q)) {
                    if first_stable && self.is_stable(&q, &loads)? {
                        return Ok(vec![q]);
                    }
                    found.push(q);
                }
            }
        }
        Ok(if first_stable { Vec::new() } else { found })
    }

    /// Newton's method on the deflated residual `K(q) prod_j (1/|q - r_j|^2 + 1)`, which keeps
    /// it from converging to the roots r_j already found; the root is polished on K itself.
    fn deflated_newton(&mut self, loads: &Loads, seed: &[f64], roots: &[Vec<f64>]) -> Result<Option<Vec<f64>>, BranchError> {
        let n = self.modes();
        let mut q = seed.to_vec();
        let mut jac = DMatrix::zeros(n, n);
        for _ in 0..DEFLATED_ITERATIONS {
            let k = match self.static_residual(&q, loads, Some(&mut jac)) {
                Ok(k) => k,
                Err(ModelError::NonFinite { .. }) => return Ok(None),
                Err(e) => return Err(e.into()),
            };
            if k.amax() <= 1e-10 {
                return Ok(self.newton_static(loads, &q, NewtonOptions::default()).ok().map(|s| s.q));
            }
            // m(q) = prod (1/d_j^2 + 1); grad m = m * sum (-2 (q - r_j) / d_j^4) / (1/d_j^2 + 1).
            let mut m = 1.0;
            let mut grad = DVector::zeros(n);
            for r in roots {
                let diff = DVector::from_iterator(n, q.iter().zip(r).map(|(a, b)| a - b));
                let d2 = diff.norm_squared().max(1e-300);
                let f = 1.0 / d2 + 1.0;
                m *= f;
                grad += diff * (-2.0 / (d2 * d2) / f);
            }
            let g_jac = &jac * m + (&k * m) * grad.transpose();
            let Some(dq) = g_jac.lu().solve(&(-&k * m)) else {
                return Ok(None);
            };
            let step = dq.amax();
            let scale = if step > 1.0 { 1.0 / step } else { 1.0 };
            for i in 0..n {
                q[i] += scale * dq[i];
            }
            if q.iter().any(|x| !x.is_finite() || x.abs() > 50.0) {
                return Ok(None);
            }
        }
        Ok(None)
    }
}
