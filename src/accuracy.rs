//! How accurate the Galerkin discretisation is, and the N a target accuracy needs
//! (docs/accuracy.md). The critical velocity and the static tip converge algebraically in N,
//! `e(N) ~ C N^-p`: fitted over twelve load cases against N = 24
//! (`cargo run --release --example convergence_study`), p = 3.1 for v_cr and 2.8 for the tip.
//! With that model the error at N is estimated from one finer solution at M:
//! `e(N) ~ |x(N) - x(M)| / (1 - (N/M)^p)` (the error of x(M) being (N/M)^p of e(N)). M = 2N + 2
//! keeps the estimate within [0.9, 1.4] of the true error of v_cr for N <= 6 at every case
//! (M = N + 2 does not: past-asymptotic oscillations for S = 4 gave ratios up to 4).

use crate::model::basis::MAX_MODES;
use crate::model::{Discretisation, Loads};
use crate::simulation::{SimConfig, SimError, Simulation};

/// The load cases (S, P, alpha, v) the convergence orders were fitted on: spread over the
/// magnetisation, the field and the flow, some near v_cr (examples/convergence_study.rs).
pub const MEASURED_CASES: [(u32, f64, f64, f64); 12] = [
    (1, 0.0, 0.0, 3.0),
    (1, 10.0, std::f64::consts::FRAC_PI_3, 3.0),
    (1, 5.0, 0.5, 5.5),
    (1, 15.0, 2.0, 2.0),
    (1, 8.0, std::f64::consts::PI, 1.0),
    (2, 10.0, std::f64::consts::FRAC_PI_3, 4.0),
    (2, 5.0, 2.5, 6.0),
    (3, 10.0, 0.8, 3.0),
    (3, 15.0, 1.5, 5.0),
    (4, 10.0, std::f64::consts::FRAC_PI_3, 2.0),
    (1, 3.0, 1.0, 6.0),
    (2, 12.0, 0.3, 6.5),
];

/// Fitted convergence order of the critical velocity in N.
pub const ORDER_CRITICAL_VELOCITY: f64 = 3.1;
/// Fitted convergence order of the static tip position in N.
pub const ORDER_TIP: f64 = 2.8;
/// The largest N [`modes_for_accuracy`] chooses.
pub const MAX_CHOSEN_MODES: usize = 24;

/// The outputs whose discretisation error is estimated, at one N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Converged {
    /// v_cr along the branch rule at the field of the loads (`Simulation::analysis`).
    pub critical_velocity: f64,
    /// (zeta1, eta1) of the branch rule's static equilibrium at the loads, in units of L.
    pub tip: (f64, f64),
}

/// Estimated discretisation errors at one N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorEstimate {
    /// |v_cr(N) - v_cr(converged)|, dimensionless like v.
    pub critical_velocity: f64,
    /// Distance of the static tip position from the converged one, in units of L.
    pub tip: f64,
}

impl ErrorEstimate {
    /// Whether both errors are below `target`: v_cr relative to `critical_velocity`, the tip
    /// relative to L.
    pub fn meets(&self, target: f64, critical_velocity: f64) -> bool {
        self.critical_velocity <= target * critical_velocity.abs() && self.tip <= target
    }
}

/// The finer N of the estimate at N: 2N + 2 (at most the core's largest N).
pub fn reference_modes(n: usize) -> usize {
    (2 * n + 2).min(MAX_MODES)
}

/// v_cr and the static tip at `loads` for `config` with N modes (the default quadrature of N).
pub fn converged_at(config: &SimConfig, modes: usize, loads: &Loads) -> Result<Converged, SimError> {
    let config = SimConfig { disc: Discretisation::for_modes(modes), ..*config };
    let mut sim = Simulation::new(config)?;
    sim.set_loads(loads.v, loads.p, loads.alpha, false)?;
    let critical_velocity = sim.analysis()?.critical_velocity;
    let q = sim.equilibrium()?;
    let t = sim.model().tip_displacement(&q)?;
    Ok(Converged { critical_velocity, tip: (t.zeta1, t.eta1) })
}

/// The error model's factor `1 / (1 - (N/M)^p)`: the error at N is the difference to M over it.
fn extrapolation(n: usize, m: usize, order: f64) -> f64 {
    1.0 / (1.0 - (n as f64 / m as f64).powf(order))
}

/// The estimated error of v_cr at N from v_cr at N (`coarse`) and at M > N (`fine`).
pub fn critical_velocity_error_between(coarse: f64, n: usize, fine: f64, m: usize) -> f64 {
    (coarse - fine).abs() * extrapolation(n, m, ORDER_CRITICAL_VELOCITY)
}

/// The estimated error of the static tip (zeta1, eta1) at N from the tips at N and at M > N.
pub fn tip_error_between(coarse: (f64, f64), n: usize, fine: (f64, f64), m: usize) -> f64 {
    (coarse.0 - fine.0).hypot(coarse.1 - fine.1) * extrapolation(n, m, ORDER_TIP)
}

/// The error model: the error at N from the solutions at N and at M > N.
pub fn estimate_between(coarse: &Converged, n: usize, fine: &Converged, m: usize) -> ErrorEstimate {
    ErrorEstimate {
        critical_velocity: critical_velocity_error_between(coarse.critical_velocity, n, fine.critical_velocity, m),
        tip: tip_error_between(coarse.tip, n, fine.tip, m),
    }
}

/// The estimated errors of `config`'s N at `loads` (one solution at [`reference_modes`]).
pub fn error_estimate(config: &SimConfig, loads: &Loads) -> Result<(Converged, ErrorEstimate), SimError> {
    let n = config.disc.modes;
    let coarse = converged_at(config, n, loads)?;
    let m = reference_modes(n);
    let fine = converged_at(config, m, loads)?;
    Ok((coarse, estimate_between(&coarse, n, &fine, m)))
}

/// The N that [`modes_for_accuracy`] chose for a target, and what it reaches there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModesChoice {
    /// The N chosen: the smallest whose estimate meets the target, or [`MAX_CHOSEN_MODES`].
    pub modes: usize,
    /// The estimated errors at that N (against N + 2).
    pub estimate: ErrorEstimate,
    /// v_cr at that N (the estimate of v_cr is relative to it).
    pub critical_velocity: f64,
    /// Whether the estimate meets the target; false only at [`MAX_CHOSEN_MODES`].
    pub met: bool,
}

impl ModesChoice {
    /// The estimated relative error of v_cr (the absolute one over |v_cr|).
    pub fn relative_critical_velocity_error(&self) -> f64 {
        self.estimate.critical_velocity / self.critical_velocity.abs()
    }
}

/// The smallest N whose estimated errors meet `target` at `loads`: predicted from the error at
/// N = 3 with the convergence model, then checked by one comparison with N + 2 (and raised by 2,
/// at most to [`MAX_CHOSEN_MODES`], until that check passes; `met` says whether it did).
pub fn modes_for_accuracy(config: &SimConfig, loads: &Loads, target: f64) -> Result<ModesChoice, SimError> {
    let base = SimConfig { disc: Discretisation::for_modes(3), ..*config };
    let (at3, e3) = error_estimate(&base, loads)?;
    let scale = e3.critical_velocity / (target * at3.critical_velocity.abs()).max(f64::MIN_POSITIVE);
    let predict = |e: f64, p: f64| (3.0 * e.max(1.0).powf(1.0 / p)).ceil() as usize;
    // N < 3 is never chosen: at N = 2 v_cr is 1-26 % off at the measured cases.
    let mut n = predict(scale, ORDER_CRITICAL_VELOCITY).max(predict(e3.tip / target, ORDER_TIP)).clamp(3, MAX_CHOSEN_MODES);
    loop {
        let coarse = converged_at(config, n, loads)?;
        let fine = converged_at(config, n + 2, loads)?;
        let e = estimate_between(&coarse, n, &fine, n + 2);
        let met = e.meets(target, coarse.critical_velocity);
        if met || n >= MAX_CHOSEN_MODES {
            return Ok(ModesChoice { modes: n, estimate: e, critical_velocity: coarse.critical_velocity, met });
        }
        n = (n + 2).min(MAX_CHOSEN_MODES);
    }
}
