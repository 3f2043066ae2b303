//! `model = auto`: at each communication step the cheapest rung of the model ladder
//! whose tip error stays within [`SimConfig::model_tolerance`](super::SimConfig) (docs/model_auto.md):
//! quasistatic where the equilibrium is stable, the inputs are slow against its relaxation and
//! no Hopf point or fold is near (the state is the equilibrium plus its first-order lag, the
//! slow manifold of the linearised pipe, docs/model.md M22); linear where the motion about the
//! equilibrium stays small (the nonlinear remainder); the exact model otherwise. The active rung
//! and the reason of the last switch are part of [`SimState`](super::SimState); the matrices of
//! the criterion are derived data, recomputed from the key kept there.

use nalgebra::{linalg::Schur, Complex, DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::{Reduction, SimError, Simulation};
use crate::model::{Loads, Model, ModelError};
use crate::solver::Stats;

/// Default [`SimConfig::model_tolerance`](super::SimConfig): the tip error (relative to L) a
/// reduced rung may add (docs/model_auto.md, "Tolerance").
pub const DEFAULT_MODEL_TOLERANCE: f64 = 1e-3;

/// The share of the tolerance a rung must meet to be entered; it is left only beyond the whole
/// tolerance (hysteresis: no switching back and forth on noise of the estimates, and room for
/// the 10 % by which a reused analysis may be off).
pub const ENTRY_SHARE: f64 = 0.5;

/// Adiabatic bound: the quasistatic rung needs at least this many relaxation times `1 / sigma`
/// before a Hopf point or a fold at the present rates (the decay rate sigma, resp. the smallest
/// squared eigenvalue modulus, extrapolated linearly to zero); the linear rung needs it before
/// a fold. Measured (docs/model_auto.md): 4 let the snap-through of a fold in alpha start from a
/// state 2e-3 to 5e-3 off the exact one; 10 keeps it within 4e-4, 20 and 40 do no better.
pub const ADIABATIC: f64 = 10.0;

/// An analysis of the criterion is reused while its decay rate and its lag matrices have changed
/// by less than this (relative) since it was made: the decay rate as its rate of change between
/// the last two analyses predicts, the lag matrices as the miss of the first-order equilibrium
/// and the distance of the inputs say ([`STALE_PER_DISTANCE`]).
pub const REUSE_CHANGE: f64 = 0.1;

/// ... and while the inputs stay within this distance `|dv| + |dP| / 10 + |dalpha|` of it (an
/// analysis of an unstable equilibrium: until the decay rate could be back at zero).
pub const REUSE_DISTANCE: f64 = 0.1;

/// The relative change of the lag matrices per unit load distance that a reused analysis is
/// taken to have (relative to the gross lag, [`Criterion::gross_lag`]): measured at most 0.5 on
/// the v ramp at v = 3, 0.2 at v = 4.5 and towards the fold in alpha, 0.06 on the field sweep
/// (docs/model_auto.md); twice the largest.
pub const STALE_PER_DISTANCE: f64 = 1.0;

/// Why `model = auto` runs the rung it runs: the reason of its last switch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Reason {
    /// A new simulation, or coordinates set from outside: the exact model, until the first
    /// step's criterion.
    #[default]
    Start,
    /// Fixed from outside ([`super::Simulation::pin_rung`]).
    Pinned,
    /// Quasistatic (with the first-order lag): the equilibrium decays at `decay` per tau and
    /// the rung's estimated tip error `error` (relative to L: transient left, second-order lag,
    /// nonlinear remainder) is within the tolerance.
    Slow { decay: f64, error: f64 },
    /// Linear: the tip effect `remainder` of the nonlinear remainder is within the tolerance.
    SmallMotion { remainder: f64 },
    /// No stable equilibrium near the state that the warm-started Newton solve finds (past a
    /// fold, or a large excursion).
    NoEquilibrium,
    /// The equilibrium is unstable: the largest real part `growth` per tau is >= 0 (above
    /// v_cr: flutter, or divergence).
    Unstable { growth: f64 },
    /// A Hopf point or fold is `to_critical` tau ahead at the present rates: fewer than
    /// [`ADIABATIC`] relaxation times `1 / decay` (or two steps).
    NearCritical { decay: f64, to_critical: f64 },
    /// The inputs are fast: the quasistatic rung's second-order and nonlinear errors `error`
    /// exceed the tolerance.
    FastInputs { error: f64 },
    /// A transient of tip amplitude `amplitude` has not decayed below the tolerance.
    Transient { amplitude: f64 },
    /// The motion is too large for the linear rung (remainder's tip effect `remainder`).
    LargeMotion { remainder: f64 },
    /// The quasistatic or linear rung's equilibrium was lost during the step (a fold or branch
    /// point was passed): the step was made again with the exact model.
    BranchLost,
}

impl Reason {
    /// The reason in words, with the tolerance it was measured against.
    pub fn describe(&self, tolerance: f64) -> String {
        match *self {
            Reason::Start => "start".into(),
            Reason::Pinned => "rung fixed from outside".into(),
            Reason::Slow { decay, error } => format!(
                "the equilibrium is stable (slowest decay rate {decay:.3e} per tau) and the inputs are slow: the quasistatic state with its first-order lag is within {error:.2e} L (entered below {:.1e} L)",
                ENTRY_SHARE * tolerance
            ),
            Reason::SmallMotion { remainder } => {
                format!("the motion about the stable equilibrium is small: nonlinear remainder's tip effect {remainder:.2e} L within {:.1e} L", ENTRY_SHARE * tolerance)
            }
            Reason::NoEquilibrium => "no stable equilibrium near the state (past a fold, or a large excursion)".into(),
            Reason::Unstable { growth } => format!("the equilibrium is unstable (largest real part {growth:.3e} per tau >= 0: past the critical flow)"),
            Reason::NearCritical { decay, to_critical } => format!(
                "a Hopf point or fold is {to_critical:.3e} tau ahead at the present rates, fewer than {ADIABATIC} relaxation times 1/{decay:.3e} (or two steps)"
            ),
            Reason::FastInputs { error } => format!("the inputs are fast: second-order lag and nonlinear remainder {error:.2e} L above the tolerance {tolerance:.1e} L"),
            Reason::Transient { amplitude } => format!("a transient of tip amplitude {amplitude:.2e} L about the quasistatic state is not within the tolerance {tolerance:.1e} L (entered below half of it)"),
            Reason::LargeMotion { remainder } => format!("the motion is large: nonlinear remainder's tip effect {remainder:.2e} L above {tolerance:.1e} L"),
            Reason::BranchLost => "the reduced rung's equilibrium was lost in the step (a fold or branch point): the step was made again with the exact model".into(),
        }
    }
}

/// What the criterion of [`Reduction::Auto`] estimates for the next step (tip errors relative
/// to L; docs/model_auto.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimates {
    /// Slowest decay rate sigma of the linearised pipe, per tau (negative: unstable).
    pub decay: f64,
    /// Its rate of change, per tau^2 (from the last two analyses).
    pub decay_rate: f64,
    /// Time (tau) to a Hopf point at the present rates (the decay rate extrapolated linearly
    /// to zero; infinite if it does not fall).
    pub to_hopf: f64,
    /// Time (tau) to a fold (the smallest squared eigenvalue modulus extrapolated linearly to
    /// zero: near a fold it is proportional to the distance; infinite if it does not fall).
    pub to_fold: f64,
    /// Whether the equilibrium passes the static test (det K_q > 0).
    pub statically_stable: bool,
    /// The first-order lag `|C e|` of the state behind the equilibrium at the end of the step,
    /// `e = -A^-2 B u' - A^-1 E v'` for ramps plus `(I - X)^-1 X (A^-1 B du + E dv)`,
    /// `X = exp(A dtau)`, for the jumps of held inputs: what the plain quasistatic rung
    /// (model = 3) misses; auto's quasistatic rung adds it.
    pub lag: f64,
    /// The size of the terms the lag is made of ([`Criterion::gross_lag`]).
    pub gross_lag: f64,
    /// Tip amplitude bound of the free transient the state carries about the lagged state.
    pub transient: f64,
    /// The second-order term of the lag, `rho` times the gross lag (the size of the terms the
    /// lag is made of), with `rho = max(|dsigma/dtau| / sigma, |d|e|/dtau| / |e|, 1 / t_fold) / sigma`
    /// plus the relative change of the analysis since it was made.
    pub second_order: f64,
    /// The nonlinear remainder's tip effect at the lagged state.
    pub nonlinear: f64,
    /// The quasistatic rung's error over the step: transient + second_order + nonlinear.
    pub quasistatic_error: f64,
    /// The linear rung's estimated tip error over the step (NaN if not evaluated).
    pub linear_error: f64,
}

/// A switch of rungs, for the FMU's log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Switch {
    /// tau at the start of the step from which the new rung runs.
    pub tau: f64,
    pub from: Reduction,
    pub to: Reduction,
    pub reason: Reason,
}

/// The state of `model = auto` (part of [`SimState`](super::SimState), so that a restored run
/// continues bit-identically).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AutoState {
    /// The rung that made the last step (Full, Linear or Quasistatic).
    pub active: Reduction,
    /// Why: the reason of the last switch.
    pub reason: Reason,
    /// Switches so far.
    pub switches: u64,
    /// Jumps of (v, P, alpha) since the last step (a zero-order hold of the inputs).
    pub jump: [f64; 3],
    /// A rung fixed from outside (None: the criterion chooses).
    pub pinned: Option<Reduction>,
    /// Where the criterion's analysis was made (its matrices are recomputed from this).
    pub analysis: Option<AnalysisKey>,
    /// (tau, decay rate, lag scale, load distance to `analysis`, slowest modulus squared) of
    /// the analysis before it: the rates of change.
    pub previous: Option<[f64; 5]>,
    /// The equilibrium of the last quasistatic step and its change over that step (empty:
    /// none; the secant warm start of the next).
    pub equilibrium: Vec<f64>,
    pub equilibrium_step: Vec<f64>,
    /// The jumps and the ramps' increments of (v, P, alpha) over the last quasistatic step.
    pub drive: [f64; 6],
    /// (tip lag, value) of the last evaluation of the quasistatic rung's nonlinear remainder.
    pub nonlinear: NonlinearMemo,
}

impl Default for AutoState {
    fn default() -> Self {
        AutoState {
            active: Reduction::Full,
            reason: Reason::Start,
            switches: 0,
            jump: [0.0; 3],
            pinned: None,
            analysis: None,
            previous: None,
            equilibrium: Vec::new(),
            equilibrium_step: Vec::new(),
            drive: [0.0; 6],
            nonlinear: None,
        }
    }
}

impl AutoState {
    /// Whether the values are finite and the rungs are rungs.
    pub fn is_valid(&self, modes: usize) -> bool {
        let rung = |r: Reduction| r != Reduction::Auto;
        let key_ok = self.analysis.as_ref().is_none_or(|k| {
            k.q.len() == modes
                && k.q.iter().chain([k.tau, k.dtau, k.decay, k.lag_scale, k.slowest].iter()).all(|x| x.is_finite())
                && k.loads.validate().is_ok()
                && k.dtau > 0.0
        });
        rung(self.active)
            && self.pinned.is_none_or(rung)
            && [&self.equilibrium, &self.equilibrium_step]
                .iter()
                .all(|v| (v.is_empty() || v.len() == modes) && v.iter().all(|x| x.is_finite() && x.abs() <= super::MAX_COORDINATE))
            && self.nonlinear.is_none_or(|(a, b)| a.is_finite() && b.is_finite())
            && self.jump.iter().chain(&self.drive).all(|x| x.is_finite())
            && self.previous.is_none_or(|p| p.iter().all(|x| x.is_finite()))
            && key_ok
    }
}

/// Where an analysis of the criterion was made: the equilibrium, its (steady) loads and the
/// step, with the two numbers the reuse rule follows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisKey {
    pub tau: f64,
    pub loads: Loads,
    /// The equilibrium (Newton's solution at `loads`).
    pub q: Vec<f64>,
    /// The communication step the zero-order-hold lag is for.
    pub dtau: f64,
    /// Slowest decay rate sigma = -max Re(eigenvalue), per tau.
    pub decay: f64,
    /// Size of the lag per unit input rate (Frobenius norm of `lag_rate`).
    pub lag_scale: f64,
    /// The smallest squared modulus of the eigenvalues, per tau^2: it falls linearly to zero
    /// at a fold (det K_q = 0), where the flow-damped first pair turns real before it.
    pub slowest: f64,
}

/// The distance of two loads for the reuse rule: `|dv| + |dP| / 10 + |dalpha|`.
pub fn load_distance(a: &Loads, b: &Loads) -> f64 {
    (a.v - b.v).abs() + 0.1 * (a.p - b.p).abs() + (a.alpha - b.alpha).abs()
}

/// The linearised pipe about an equilibrium, as the criterion uses it (docs/model.md section 14,
/// docs/model_auto.md): `x' = A x + B du + E dv/dtau` with x = y - y_s, the tip map C.
#[derive(Debug, Clone)]
pub(super) struct Criterion {
    pub key: AnalysisKey,
    /// Whether the equilibrium passes the static test (det K_q > 0).
    pub statically_stable: bool,
    /// The first-order state matrix and its LU factors.
    a: DMatrix<f64>,
    a_lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    /// d y_s / d(v, P, alpha) = -A^-1 B (2N x 3; its p rows are zero).
    dys_du: DMatrix<f64>,
    /// The state's lag behind y_s per unit rate (v', P', alpha') of a ramp:
    /// `-A^-2 B u' - A^-1 E v'` (docs/model.md M37; 2N x 3).
    lag_rate: DMatrix<f64>,
    /// The lag at the end of a step per unit jump of the held inputs at its start, in the
    /// periodic state of a staircase of such jumps: `(I - X)^-1 X (A^-1 B du + E dv)`,
    /// X = exp(A dtau) (M38; 2N x 3).
    lag_jump: DMatrix<f64>,
    /// ... and at the start of the step, right after the jump: `(I - X)^-1 (A^-1 B du + E dv)`.
    lag_jump_start: DMatrix<f64>,
    /// The tip map d(zeta1, eta1)/dy (2 x 2N; zero on p).
    c_tip: DMatrix<f64>,
    /// Modal decomposition for the amplitude of a free transient (M39; None if the
    /// eigenvectors are ill-conditioned: then no transient counts as decayed).
    modal: Option<Modal>,
}

/// The modes v_k of A for the amplitude of a free transient.
#[derive(Debug, Clone)]
struct Modal {
    /// C V: the tip displacement (zeta1, eta1) of each mode (2 x 2N).
    tip: DMatrix<Complex<f64>>,
    /// V^-1: a state's modal coordinates.
    inverse: DMatrix<Complex<f64>>,
}

/// (tip lag, value) of the last evaluation of the quasistatic rung's nonlinear remainder.
pub type NonlinearMemo = Option<(f64, f64)>;

/// The 2-norm of a tip vector (zeta1, eta1).
fn tip_norm(v: &DVector<f64>) -> f64 {
    v.norm()
}

impl Criterion {
    /// The criterion's matrices at the equilibrium `q` of the steady `loads` for steps of `dtau`.
    pub fn new(model: &mut Model, q: &[f64], loads: &Loads, dtau: f64, tau: f64) -> Result<Criterion, SimError> {
        let n = model.modes();
        let steady = loads.held();
        let mut kq = DMatrix::zeros(n, n);
        model.static_residual(q, &steady, Some(&mut kq))?;
        let statically_stable = Model::statically_stable(&kq, steady.v);
        let ss = model.state_space(q, &steady)?;
        let eig = Schur::try_new(ss.a.clone(), f64::EPSILON, 10_000)
            .ok_or(SimError::Stability(crate::model::stability::StabilityError::EigenNoConvergence))?
            .complex_eigenvalues();
        let growth = eig.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        let a_lu = ss.a.clone().lu();
        let singular = || SimError::Model(ModelError::NonFinite { what: "the inverse of the linearised pipe's state matrix" });
        let aib = a_lu.solve(&ss.b).ok_or_else(singular)?;
        let aie = a_lu.solve(&ss.e).ok_or_else(singular)?;
        let a2b = a_lu.solve(&aib).ok_or_else(singular)?;
        let mut lag_rate = -&a2b;
        lag_rate.column_mut(0).axpy(-1.0, &aie, 1.0);
        // The staircase of a zero-order hold: the jump moves the equilibrium by -A^-1 B du
        // and the state by E dv (the flow impulse).
        let mut kick = aib.clone();
        kick.column_mut(0).axpy(1.0, &ss.e, 1.0);
        let x = (&ss.a * dtau).exp();
        let i_minus_x = DMatrix::identity(2 * n, 2 * n) - &x;
        let lu = i_minus_x.lu();
        let lag_jump_start = lu.solve(&kick).ok_or_else(singular)?;
        let lag_jump = &x * &lag_jump_start;
        let c_tip = ss.c.rows(0, 2).into_owned();
        let lag_scale = (&c_tip * &lag_rate).norm();
        let modal = modal_decomposition(&ss.a, &eig, &c_tip);
        let slowest = eig.iter().map(|z| z.norm_sqr()).fold(f64::INFINITY, f64::min);
        let key = AnalysisKey { tau, loads: steady, q: q.to_vec(), dtau, decay: -growth, lag_scale, slowest };
        Ok(Criterion { key, statically_stable, a: ss.a, a_lu, dys_du: -aib, lag_rate, lag_jump, lag_jump_start, c_tip, modal })
    }

    /// The rates (v', P', alpha') and jumps of the loads as vectors.
    fn rates(loads: &Loads) -> DVector<f64> {
        DVector::from_vec(vec![loads.v_rate, loads.p_rate, loads.alpha_rate])
    }

    /// The equilibrium state (q_s, 0) at `loads` to first order from the analysis'.
    pub fn equilibrium_near(&self, loads: &Loads) -> DVector<f64> {
        let n = self.key.q.len();
        let k = &self.key.loads;
        let du = DVector::from_vec(vec![loads.v - k.v, loads.p - k.p, loads.alpha - k.alpha]);
        let mut y = &self.dys_du * du;
        for i in 0..n {
            y[i] += self.key.q[i];
        }
        y
    }

    /// The state's expected deviation from y_s at the end of a step (the lag of the ramps and
    /// of the staircase of jumps) and at its start.
    fn expected_lag(&self, loads: &Loads, jump: &[f64; 3]) -> (DVector<f64>, DVector<f64>) {
        let j = DVector::from_column_slice(jump);
        let ramp = &self.lag_rate * Self::rates(loads);
        (&ramp + &self.lag_jump * &j, ramp + &self.lag_jump_start * j)
    }

    /// The first-order lag state at the end of a step with these loads and jumps (M37 + M38).
    pub fn lag_state(&self, loads: &Loads, jump: &[f64; 3]) -> DVector<f64> {
        self.expected_lag(loads, jump).0
    }

    /// The error estimates of the quasistatic rung (with its first-order lag) over a step from
    /// the state `y` about the equilibrium state `ys` with these loads and jumps, as tip errors relative to L: (the first-order
    /// lag |C e| itself, the amplitude of the free transient the state carries, the
    /// second-order term `rho` times the gross lag ([`Criterion::gross_lag`]), the nonlinear
    /// remainder's effect at the lagged state).
    ///
    /// The nonlinear term is quadratic in the lag: it is evaluated (one acceleration) when the
    /// lag left [1/2, 2] times the one of `memo` = (lag, value) of its last evaluation, else
    /// scaled from it; `memo` is updated.
    pub fn quasistatic_error(
        &self,
        model: &mut Model,
        y: &[f64],
        ys: &DVector<f64>,
        (loads, jump): (&Loads, &[f64; 3]),
        rho: f64,
        memo: &mut NonlinearMemo,
    ) -> Result<[f64; 4], SimError> {
        let (end, start) = self.expected_lag(loads, jump);
        let lag = tip_norm(&(&self.c_tip * &end));
        let gross = self.gross_lag(loads, jump);
        let free = DVector::from_column_slice(y) - ys - start;
        let transient = self.transient_amplitude(&free);
        let nonlinear = match *memo {
            _ if lag == 0.0 => 0.0,
            Some((at, value)) if at > 0.0 && (0.5..=2.0).contains(&(lag / at)) => value * (lag / at).powi(2),
            _ => {
                let lagged = ys + &end;
                let value = self.remainder_effect(model, lagged.as_slice(), ys, loads)?;
                *memo = Some((lag, value));
                value
            }
        };
        Ok([lag, transient, rho * gross, nonlinear])
    }

    /// The size of the terms the lag is made of, which may cancel in it: the ramp's lag at the
    /// mean rate `u' + du / dtau` plus half a step's motion of the equilibrium (a zero-order hold
    /// lags its inputs by half a step). Errors of the lag matrices scale with this, not with
    /// the lag.
    pub fn gross_lag(&self, loads: &Loads, jump: &[f64; 3]) -> f64 {
        let j = DVector::from_column_slice(jump);
        let mean_rate = Self::rates(loads) + &j / self.key.dtau;
        tip_norm(&(&self.c_tip * (&self.lag_rate * mean_rate))) + 0.5 * tip_norm(&(&self.c_tip * (&self.dys_du * j)))
    }

    /// The tip amplitude bound of the free motion from the deviation `x`:
    /// `sum_k |C v_k| |c_k|` for `x = sum_k c_k v_k` (modes v_k of A; M39).
    fn transient_amplitude(&self, x: &DVector<f64>) -> f64 {
        let Some(Modal { tip: cv, inverse }) = &self.modal else { return f64::INFINITY };
        let xc: DVector<Complex<f64>> = x.map(|r| Complex::new(r, 0.0));
        let c = inverse * xc;
        (0..c.len()).map(|k| c[k].norm() * (cv[(0, k)].norm_sqr() + cv[(1, k)].norm_sqr()).sqrt()).sum()
    }

    /// The tip effect `|C A^-1 (0, r)|` of the nonlinear remainder
    /// `r = a(q, p) - A_qq (q - q_s) - A_qp p` at the state `y` about the equilibrium `ys`:
    /// the quasistatic response to what the linearisation misses.
    fn remainder_effect(&self, model: &mut Model, y: &[f64], ys: &DVector<f64>, loads: &Loads) -> Result<f64, SimError> {
        let n = self.key.q.len();
        let mut acc = vec![0.0; n];
        model.acceleration(&y[..n], &y[n..], &loads.held(), &mut acc)?;
        let x = DVector::from_column_slice(y) - ys;
        let ax = &self.a * &x;
        let mut r = DVector::zeros(2 * n);
        for i in 0..n {
            r[n + i] = acc[i] - ax[n + i];
        }
        let response = self.a_lu.solve(&r).ok_or(SimError::Model(ModelError::NonFinite { what: "the linear remainder's response" }))?;
        Ok(tip_norm(&(&self.c_tip * response)))
    }

    /// The tip effect of the linear rung's error over a step from the state `y` about the
    /// equilibrium state `ys`: the nonlinear remainder's ([`Criterion::remainder_effect`]; the
    /// rung takes the inputs' ramps at first order).
    pub fn linear_error(&self, model: &mut Model, y: &[f64], ys: &DVector<f64>, loads: &Loads) -> Result<f64, SimError> {
        self.remainder_effect(model, y, ys, loads)
    }
}

/// Eigenvectors of A by inverse iteration in complex arithmetic (two steps from a fixed start
/// at each eigenvalue shifted by 1e-10 of its size), their tip images C V and V^-1; None if V
/// is singular or ill-conditioned (a defective pair near an exceptional point).
fn modal_decomposition(a: &DMatrix<f64>, eig: &DVector<Complex<f64>>, c_tip: &DMatrix<f64>) -> Option<Modal> {
    let m = a.nrows();
    let ac: DMatrix<Complex<f64>> = a.map(|x| Complex::new(x, 0.0));
    let mut v = DMatrix::<Complex<f64>>::zeros(m, m);
    for (k, lambda) in eig.iter().enumerate() {
        let shift = lambda + Complex::new(1e-10 * (1.0 + lambda.norm()), 0.0);
        let lu = (&ac - DMatrix::<Complex<f64>>::identity(m, m) * shift).lu();
        let mut x = DVector::from_fn(m, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.05 * i as f64));
        for _ in 0..2 {
            x = lu.solve(&x)?;
            let norm = x.norm();
            if !(norm.is_finite() && norm > 0.0) {
                return None;
            }
            x /= Complex::new(norm, 0.0);
        }
        v.set_column(k, &x);
    }
    let w = v.clone().try_inverse()?;
    // A condition number beyond 1e8 makes the modal amplitudes meaningless.
    let cond = v.norm() * w.norm();
    if !(cond.is_finite() && cond < 1e8) {
        return None;
    }
    let cc: DMatrix<Complex<f64>> = c_tip.map(|x| Complex::new(x, 0.0));
    Some(Modal { tip: cc * v, inverse: w })
}

/// The decay rate now and the rates of change the criterion reads from its analyses.
struct Trend {
    /// Slowest decay rate, extrapolated to now.
    decay: f64,
    /// d decay / dtau.
    decay_rate: f64,
    /// d lag_scale / dtau relative to lag_scale.
    lag_rate: f64,
    /// The relative change of the analysis' decay rate and lag since it was made.
    stale: f64,
    /// Time (tau) until a Hopf point at the present rates: the decay rate extrapolated
    /// linearly to zero (infinite if it does not fall).
    to_hopf: f64,
    /// Time (tau) until a fold: the slowest squared modulus extrapolated linearly to zero.
    to_fold: f64,
}

/// What a failed auto step must put back (the integrator only once a switch touched it).
struct Undo {
    y: Vec<f64>,
    auto: AutoState,
    linear_reference: Vec<f64>,
    quasistatic_unstable: bool,
    integrator: Option<crate::solver::IntegratorState>,
    switches: usize,
}

/// Newton iterations the criterion and the auto rungs allow a warm-started static solve: a
/// converging one from a nearby equilibrium takes 1 to 4.
const NEWTON_ITERATIONS: usize = 20;

impl Simulation {
    /// The rung that makes the steps: the configured one, or the one [`Reduction::Auto`] runs.
    pub fn active_rung(&self) -> Reduction {
        match self.config.reduction {
            Reduction::Auto => self.state.auto.active,
            r => r,
        }
    }

    /// [`Reduction::Auto`] only: fix its rung from outside from the next step on (a hand-picked
    /// sequence, with auto's hand-overs), or let the criterion choose again (None).
    pub fn pin_rung(&mut self, rung: Option<Reduction>) -> Result<(), SimError> {
        if self.config.reduction != Reduction::Auto || rung == Some(Reduction::Auto) {
            return Err(SimError::InvalidState("pin_rung: a rung (Full, Linear or Quasistatic) of a model = auto simulation".into()));
        }
        self.state.auto.pinned = rung;
        Ok(())
    }

    /// The switches of [`Reduction::Auto`] since the last call.
    pub fn take_switches(&mut self) -> Vec<Switch> {
        std::mem::take(&mut self.switches)
    }

    /// A step of [`Reduction::Auto`]: choose the rung, hand over to it, make the step (again
    /// with the exact model if a reduced rung lost its equilibrium). On error the state is as
    /// it was.
    pub(super) fn advance_auto(&mut self, dtau: f64) -> Result<Stats, SimError> {
        if dtau == 0.0 {
            return self.advance_rung(self.state.auto.active, 0.0);
        }
        let mut undo = Undo {
            y: self.state.y.clone(),
            auto: self.state.auto.clone(),
            linear_reference: self.state.linear_reference.clone(),
            quasistatic_unstable: self.state.quasistatic_unstable,
            integrator: None,
            switches: self.switches.len(),
        };
        match self.auto_step(dtau, &mut undo) {
            Ok(stats) => {
                self.state.auto.jump = [0.0; 3];
                Ok(stats)
            }
            Err(e) => {
                self.state.y = undo.y;
                self.state.auto = undo.auto;
                self.state.linear_reference = undo.linear_reference;
                self.state.quasistatic_unstable = undo.quasistatic_unstable;
                if let Some(ig) = undo.integrator {
                    self.state.integrator = ig;
                }
                self.switches.truncate(undo.switches);
                self.linear = None;
                Err(e)
            }
        }
    }

    fn auto_step(&mut self, dtau: f64, undo: &mut Undo) -> Result<Stats, SimError> {
        let jump = self.state.auto.jump;
        let (to, reason) = match self.state.auto.pinned {
            Some(rung) => (rung, Reason::Pinned),
            None => self.choose_rung(dtau, &jump)?,
        };
        if to != self.state.auto.active {
            self.switch_to(to, reason, undo);
        }
        let kept = match to {
            Reduction::Quasistatic => {
                if let Some(stats) = self.auto_quasistatic_step(dtau)? {
                    return Ok(stats);
                }
                false
            }
            Reduction::Linear => self.auto_linear_reference()?,
            _ => true,
        };
        if !kept {
            self.switch_to(Reduction::Full, Reason::BranchLost, undo);
        }
        self.advance_rung(self.state.auto.active, dtau)
    }

    /// Hand over to another rung at the current point. The state stays as it is: the
    /// quasistatic rung keeps the velocity of its path in p (`(q_k - q_{k-1}) / dtau`), so the
    /// exact or linear model starts from the equilibrium with that velocity; into the
    /// quasistatic rung only once the criterion found the transient decayed.
    fn switch_to(&mut self, to: Reduction, reason: Reason, undo: &mut Undo) {
        let from = self.state.auto.active;
        if undo.integrator.is_none() {
            undo.integrator = Some(self.state.integrator.clone());
        }
        // Another system from here on: no warm data of the last one.
        let ig = &mut self.state.integrator;
        ig.restart();
        ig.stiff = false;
        ig.stiff_hits = 0;
        if to == Reduction::Linear {
            let n = self.modes();
            self.state.linear_reference = match &self.criterion {
                Some(c) => c.equilibrium_near(&self.effective_loads().held()).as_slice()[..n].to_vec(),
                None => self.state.y[..n].to_vec(),
            };
            self.linear = None;
        }
        let a = &mut self.state.auto;
        if to != Reduction::Quasistatic {
            a.equilibrium.clear();
            a.equilibrium_step.clear();
        }
        a.active = to;
        a.reason = reason;
        a.switches += 1;
        self.switches.push(Switch { tau: self.state.tau, from, to, reason });
    }

    /// The criterion's estimates for a step of `dtau` from the current state (as
    /// [`Reduction::Auto`] evaluates them before each step; None: no equilibrium near the state).
    pub fn auto_estimates(&mut self, dtau: f64) -> Result<Option<Estimates>, SimError> {
        if self.config.reduction != Reduction::Auto || !(dtau > 0.0 && dtau.is_finite()) {
            return Err(SimError::InvalidState("auto_estimates: a model = auto simulation and a step > 0".into()));
        }
        // A look only: the analysis it may make is not kept (the run goes on as without it).
        let kept = self.state.auto.clone();
        let jump = kept.jump;
        let result = self.estimates(dtau, &jump, true);
        self.state.auto = kept;
        result
    }

    /// The estimates; `linear` false skips the linear rung's (one acceleration).
    fn estimates(&mut self, dtau: f64, jump: &[f64; 3], linear: bool) -> Result<Option<Estimates>, SimError> {
        let loads = self.effective_loads();
        let Some(mut trend) = self.criterion_for(dtau, false)? else {
            return Ok(None);
        };
        let y = self.state.y.clone();
        let (mut ys, mut measured) = if trend.decay > 0.0 { self.equilibrium_now(jump) } else { (DVector::zeros(y.len()), 0.0) };
        let distance = |s: &Self| s.state.auto.analysis.as_ref().map_or(0.0, |k| load_distance(&s.effective_loads().held(), &k.loads));
        measured = measured.max(STALE_PER_DISTANCE * distance(self));
        if trend.decay > 0.0 && (trend.stale > 0.0 || measured > 0.0) {
            // A reused analysis that has changed by more than REUSE_CHANGE, or whose change would
            // take more than a quarter of the entry share of the tolerance: a new one (cheaper
            // than a needless exact step).
            let crit = self.criterion.as_ref().expect("criterion_for fills it");
            let lag = crit.gross_lag(&loads, jump);
            let stale = trend.stale.max(measured);
            if stale > REUSE_CHANGE || stale * lag > 0.25 * ENTRY_SHARE * self.config.model_tolerance {
                match self.criterion_for(dtau, true)? {
                    Some(t) => trend = t,
                    None => return Ok(None),
                }
                (ys, measured) = if trend.decay > 0.0 { self.equilibrium_now(jump) } else { (DVector::zeros(y.len()), 0.0) };
                measured = measured.max(STALE_PER_DISTANCE * distance(self));
            }
        }
        let Trend { decay, decay_rate, lag_rate, stale, to_hopf, to_fold } = trend;
        // The next term of the slow-manifold expansion, relative to the first: the relative
        // change of the lag and of the slowest time scale within one relaxation time 1/sigma,
        // plus what the analysis' matrices may have changed since they were made.
        let rho = if decay > 0.0 {
            (decay_rate.abs() / decay).max(lag_rate.abs()).max(1.0 / to_fold) / decay + stale.max(measured)
        } else {
            f64::INFINITY
        };
        let crit = self.criterion.as_ref().expect("criterion_for fills it");
        let statically_stable = crit.statically_stable;
        let [lag, transient, second_order, nonlinear] =
            crit.quasistatic_error(&mut self.model, &y, &ys, (&loads, jump), rho, &mut self.state.auto.nonlinear)?;
        let linear_error = if linear { crit.linear_error(&mut self.model, &y, &ys, &loads)? } else { f64::NAN };
        Ok(Some(Estimates {
            decay,
            decay_rate,
            to_hopf,
            to_fold,
            statically_stable,
            lag,
            gross_lag: crit.gross_lag(&loads, jump),
            transient,
            second_order,
            nonlinear,
            quasistatic_error: transient + second_order + nonlinear,
            linear_error,
        }))
    }

    /// The equilibrium state (q_s, 0) of the loads now, to second order: on the quasistatic
    /// rung its last equilibrium moved by the jump with dq_s/du; otherwise Newton from the
    /// analysis' first-order one (itself if Newton fails).
    ///
    /// Also the measured staleness of the analysis: with `q(u) = q_a + J du + H du^2 / 2`, the
    /// first-order prediction misses `H du^2 / 2`, so `2 |miss| / |J du|` is the relative change
    /// of J (which the lag matrices follow) since the analysis, along the inputs' actual path.
    fn equilibrium_now(&mut self, jump: &[f64; 3]) -> (DVector<f64>, f64) {
        let n = self.modes();
        let loads = self.effective_loads().held();
        let crit = self.criterion.as_ref().expect("an analysis");
        let first = crit.equilibrium_near(&loads);
        let staleness = |accurate: &[f64], predicted: &DVector<f64>| {
            let moved = (0..n).map(|i| (predicted[i] - crit.key.q[i]).abs()).fold(0.0, f64::max);
            let miss = (0..n).map(|i| (accurate[i] - predicted[i]).abs()).fold(0.0, f64::max);
            if moved > 0.0 {
                2.0 * miss / moved
            } else {
                0.0
            }
        };
        let last = &self.state.auto.equilibrium;
        if self.state.auto.active == Reduction::Quasistatic && last.len() == n {
            let before = crit.equilibrium_near(&Loads::steady(loads.v - jump[0], loads.p - jump[1], loads.alpha - jump[2]));
            let stale = staleness(last, &before);
            let d = &first - before;
            return (DVector::from_fn(2 * n, |i, _| if i < n { last[i] + d[i] } else { 0.0 }), stale);
        }
        if loads == crit.key.loads {
            // The analysis' own equilibrium (Newton's at these loads).
            return (first, 0.0);
        }
        let opts = crate::model::statics::NewtonOptions { max_iterations: NEWTON_ITERATIONS, ..Default::default() };
        match self.model.newton_static(&loads, &first.as_slice()[..n], opts) {
            Ok(sol) => {
                let crit = self.criterion.as_ref().expect("an analysis");
                let moved = (0..n).map(|i| (first[i] - crit.key.q[i]).abs()).fold(0.0, f64::max);
                let miss = (0..n).map(|i| (sol.q[i] - first[i]).abs()).fold(0.0, f64::max);
                let stale = if moved > 0.0 { 2.0 * miss / moved } else { 0.0 };
                (DVector::from_fn(2 * n, |i, _| if i < n { sol.q[i] } else { 0.0 }), stale)
            }
            Err(_) => (first, f64::INFINITY),
        }
    }

    /// The rung for the next step of `dtau` (docs/model_auto.md, "The criterion").
    fn choose_rung(&mut self, dtau: f64, jump: &[f64; 3]) -> Result<(Reduction, Reason), SimError> {
        let active = self.state.auto.active;
        let budget = self.config.model_tolerance;
        let share = |rung: Reduction| if active == rung { 1.0 } else { ENTRY_SHARE };
        let Some(e) = self.estimates(dtau, jump, false)? else {
            return Ok((Reduction::Full, Reason::NoEquilibrium));
        };
        let decay = e.decay;
        if decay <= 0.0 {
            return Ok((Reduction::Full, Reason::Unstable { growth: -decay }));
        }
        if !e.statically_stable {
            return Ok((Reduction::Full, Reason::NoEquilibrium));
        }
        // Fewer than ADIABATIC relaxation times 1/sigma (or two steps) to a Hopf point or fold.
        let near = |t: f64| t * decay < ADIABATIC || t < 2.0 * dtau;
        let (near_hopf, near_fold) = (near(e.to_hopf), near(e.to_fold));
        let near_critical = near_hopf || near_fold;
        let limit = share(Reduction::Quasistatic) * budget;
        let quasistatic_refusal = if near_critical {
            Reason::NearCritical { decay, to_critical: e.to_hopf.min(e.to_fold) }
        } else if e.quasistatic_error <= limit {
            return Ok((Reduction::Quasistatic, Reason::Slow { decay, error: e.quasistatic_error }));
        } else if e.transient >= e.second_order + e.nonlinear {
            Reason::Transient { amplitude: e.transient }
        } else {
            Reason::FastInputs { error: e.second_order + e.nonlinear }
        };
        let remainder = {
            let y = self.state.y.clone();
            let loads = self.effective_loads();
            let (ys, _) = self.equilibrium_now(jump);
            let crit = self.criterion.as_ref().expect("criterion_for fills it");
            crit.linear_error(&mut self.model, &y, &ys, &loads)?
        };
        // The linear rung carries the pipe past a Hopf point (its motion is linear there while
        // small), not into a fold (a quadratic effect).
        if near_fold {
            return Ok((Reduction::Full, quasistatic_refusal));
        }
        if remainder <= share(Reduction::Linear) * budget {
            return Ok((Reduction::Linear, Reason::SmallMotion { remainder }));
        }
        Ok((Reduction::Full, if active == Reduction::Linear { Reason::LargeMotion { remainder } } else { quasistatic_refusal }))
    }

    /// The criterion's analysis for a step of `dtau` from now: the decay rate (extrapolated
    /// from the analysis) and its rate of change. A new analysis (Newton's equilibrium near
    /// the state, the linearised pipe there) unless the last one may be reused
    /// ([`REUSE_CHANGE`], [`REUSE_DISTANCE`]); None if there is no equilibrium near the state.
    fn criterion_for(&mut self, dtau: f64, refresh: bool) -> Result<Option<Trend>, SimError> {
        let n = self.modes();
        let loads = self.effective_loads().held();
        let tau = self.state.tau;
        // Rates of change per tau (decay, lag scale) and slope of the decay per unit load
        // distance, from the analysis and the one before it.
        let rates = |key: &AnalysisKey, previous: Option<[f64; 5]>| match previous {
            Some([t, d, g, dist, m]) if key.tau > t => {
                let span = key.tau - t;
                let slope = if dist > 0.0 { (key.decay - d) / dist } else { 0.0 };
                ((key.decay - d) / span, (key.lag_scale - g) / span, slope, (key.slowest - m) / span)
            }
            _ => (0.0, 0.0, 0.0, 0.0),
        };
        // Time to a critical point from the value now and its rate.
        let to_zero = |value: f64, rate: f64| if rate < 0.0 && value > 0.0 { value / -rate } else { f64::INFINITY };
        if let Some(key) = self.state.auto.analysis.as_ref().filter(|_| !refresh) {
            let previous = self.state.auto.previous;
            let (decay_rate, lag_rate, slope, slowest_rate) = rates(key, previous);
            let dt = tau - key.tau;
            let distance = load_distance(&loads, &key.loads);
            let fits = key.q.len() == n && key.dtau == dtau;
            let reusable = if key.decay <= 0.0 {
                // Unstable: only the exact model runs; again once the decay could be back at 0.
                fits && distance <= 1.0 && (distance == 0.0 || (previous.is_some() && distance * slope.abs() <= 0.5 * key.decay.abs()))
            } else {
                fits && distance <= REUSE_DISTANCE
                    && (distance == 0.0 || previous.is_some())
                    && dt * decay_rate.abs() <= REUSE_CHANGE * key.decay
                    && dt * lag_rate.abs() <= REUSE_CHANGE * key.lag_scale
            };
            if reusable {
                if self.criterion.as_ref().is_none_or(|c| &c.key != key) {
                    let key = key.clone();
                    self.criterion = Some(Criterion::new(&mut self.model, &key.q, &key.loads, key.dtau, key.tau)?);
                }
                let lag_rate = lag_rate / key.lag_scale.max(f64::MIN_POSITIVE);
                let stale = dt * decay_rate.abs() / key.decay.abs().max(f64::MIN_POSITIVE);
                let decay = key.decay + decay_rate * dt;
                let (to_hopf, to_fold) = (to_zero(decay, decay_rate), to_zero(key.slowest + slowest_rate * dt, slowest_rate));
                return Ok(Some(Trend { decay, decay_rate, lag_rate, stale, to_hopf, to_fold }));
            }
        }
        // The equilibrium near the state: from the linear rung's reference or the state's q.
        let warm = if self.state.auto.active == Reduction::Linear && self.state.linear_reference.len() == n {
            self.state.linear_reference.clone()
        } else {
            self.state.y[..n].to_vec()
        };
        let opts = crate::model::statics::NewtonOptions { max_iterations: NEWTON_ITERATIONS, ..Default::default() };
        let Ok(sol) = self.model.newton_static(&loads, &warm, opts) else {
            return Ok(None);
        };
        let crit = Criterion::new(&mut self.model, &sol.q, &loads, dtau, tau)?;
        let key = crit.key.clone();
        let a = &mut self.state.auto;
        a.previous = a.analysis.as_ref().map(|k| [k.tau, k.decay, k.lag_scale, load_distance(&key.loads, &k.loads), k.slowest]);
        let (decay_rate, lag_rate, _, slowest_rate) = rates(&key, a.previous);
        a.analysis = Some(key.clone());
        self.criterion = Some(crit);
        let (to_hopf, to_fold) = (to_zero(key.decay, decay_rate), to_zero(key.slowest, slowest_rate));
        let lag_rate = lag_rate / key.lag_scale.max(f64::MIN_POSITIVE);
        Ok(Some(Trend { decay: key.decay, decay_rate, lag_rate, stale: 0.0, to_hopf, to_fold }))
    }

    /// A quasistatic step of auto: Newton from the criterion's first-order prediction of the
    /// equilibrium at the end-of-step loads; the state becomes (q_s, (q_s - q) / dtau). None if
    /// the equilibrium's branch is lost (no convergence, the static test fails, or Newton lands
    /// far from the prediction): the caller makes the step with the exact model.
    fn auto_quasistatic_step(&mut self, dtau: f64) -> Result<Option<Stats>, SimError> {
        let n = self.modes();
        let mut end = self.state.loads.after(dtau);
        if let Some(lag) = self.lag() {
            (end.p, end.alpha) = lag.at(&self.state.loads, dtau);
        }
        let steady = end.held();
        let q_old = self.state.y[..n].to_vec();
        let a = &self.state.auto;
        if a.pinned.is_none() && a.equilibrium.len() == n && a.jump == [0.0; 3] && !self.inputs_move() && a.drive == [0.0; 6] {
            // Held inputs, no jump, and the last step held too: the state is the equilibrium
            // at rest (its lag is zero), which the step keeps.
            if self.state.y[n..].iter().all(|p| *p == 0.0) && self.state.y[..n] == a.equilibrium[..] {
                self.finish_step(dtau);
                return Ok(Some(Stats { accepted: 1, ..Stats::default() }));
            }
        }
        // The last equilibrium moved to the end-of-step loads with the criterion's dq_s/du (the
        // loads before this step's jumps: `loads - jump`), else its first-order equilibrium, else
        // (a pinned rung) the path's own secant.
        let l = &self.state.loads;
        let j = &self.state.auto.jump;
        let drive = [j[0], j[1], j[2], l.v_rate * dtau, l.p_rate * dtau, l.alpha_rate * dtau];
        let last = &self.state.auto.equilibrium;
        let last_step = &self.state.auto.equilibrium_step;
        let predicted: Vec<f64> = match &self.criterion {
            // Steady inputs: the secant of the last two equilibria.
            Some(_)
                if self.state.auto.pinned.is_none()
                    && last.len() == n
                    && last_step.len() == n
                    && same_drive(&drive, &self.state.auto.drive) =>
            {
                (0..n).map(|i| last[i] + last_step[i]).collect()
            }
            Some(c) if self.state.auto.pinned.is_none() && last.len() == n => {
                let j = self.state.auto.jump;
                let l = &self.state.loads;
                let before = Loads::steady(l.v - j[0], l.p - j[1], l.alpha - j[2]);
                let d = c.equilibrium_near(&steady) - c.equilibrium_near(&before);
                (0..n).map(|i| last[i] + d[i]).collect()
            }
            Some(c) if self.state.auto.pinned.is_none() => c.equilibrium_near(&steady).as_slice()[..n].to_vec(),
            _ => (0..n).map(|i| q_old[i] + dtau * self.state.y[n + i]).collect(),
        };
        let opts = crate::model::statics::NewtonOptions { max_iterations: NEWTON_ITERATIONS, ..Default::default() };
        let Ok(sol) = self.model.newton_static(&steady, &predicted, opts) else {
            return Ok(None);
        };
        let moved = max_abs_diff(&predicted, &q_old);
        // A snap moves q by order one; Newton's answer is within second order of the prediction.
        if !Model::statically_stable(&sol.stiffness, steady.v) || max_abs_diff(&sol.q, &predicted) > moved.max(1e-2) {
            return Ok(None);
        }
        match (&self.criterion, self.state.auto.pinned) {
            // Auto: the equilibrium plus its first-order lag, the slow-manifold state the exact
            // dynamics follow (docs/model_auto.md): its velocity is that of the path.
            (Some(c), None) => {
                let e = c.lag_state(&self.state.loads, &self.state.auto.jump);
                for i in 0..n {
                    self.state.y[i] = sol.q[i] + e[i];
                    self.state.y[n + i] = e[n + i];
                }
            }
            // A pinned (hand-picked) plain quasistatic rung: the equilibrium with the velocity
            // of its path.
            _ => {
                for i in 0..n {
                    self.state.y[n + i] = (sol.q[i] - q_old[i]) / dtau;
                    self.state.y[i] = sol.q[i];
                }
            }
        }
        let a = &mut self.state.auto;
        a.drive = drive;
        a.equilibrium_step = if a.equilibrium.len() == n { (0..n).map(|i| sol.q[i] - a.equilibrium[i]).collect() } else { Vec::new() };
        a.equilibrium = sol.q;
        self.finish_step(dtau);
        Ok(Some(Stats { rhs_calls: sol.iterations as u64, accepted: 1, ..Stats::default() }))
    }

    /// Before a linear step of auto: the reference equilibrium followed to the loads by Newton
    /// (warm from the last one); false if its branch is lost (the step goes to the exact model).
    fn auto_linear_reference(&mut self) -> Result<bool, SimError> {
        let n = self.modes();
        let loads = self.effective_loads().held();
        if self.state.linear_reference.len() != n {
            self.state.linear_reference = self.state.y[..n].to_vec();
        }
        let warm = self.state.linear_reference.clone();
        let opts = crate::model::statics::NewtonOptions { max_iterations: NEWTON_ITERATIONS, ..Default::default() };
        let Ok(sol) = self.model.newton_static(&loads, &warm, opts) else {
            return Ok(false);
        };
        if !Model::statically_stable(&sol.stiffness, loads.v) || max_abs_diff(&sol.q, &warm) > 0.1 {
            return Ok(false);
        }
        self.state.linear_reference = sol.q;
        Ok(true)
    }
}

/// Whether two steps move the inputs alike (to 1 %): the secant of the equilibria predicts.
fn same_drive(a: &[f64; 6], b: &[f64; 6]) -> bool {
    let scale = a.iter().chain(b).fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 0.01 * scale)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}
