//! The step loop shared by the explicit embedded Runge-Kutta pairs (DOPRI5, DOP853): step
//! clipping at the end of a call, step-count and underflow limits, rejection of non-finite
//! errors, acceptance with FSAL, the optional stiffness check of `auto`, and the PI step-size
//! controller (Hairer, Norsett & Wanner, Solving ODEs I, II.4). Each pair supplies its stages,
//! its error norm and its controller constants through [`EmbeddedPair`].

use super::{at_end, clip_step, eval, initial_step, IntegratorState, OdeSystem, SolverError, MAX_STEPS_PER_CALL};

/// How a call ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// `t_end` reached.
    Done,
    /// Stiffness detected at the returned `t` (only when detection is on); `t < t_end`.
    Stiff,
}

/// Where one step starts, its size and the tolerances it is held to.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Step {
    pub t: f64,
    pub h: f64,
    pub rtol: f64,
    pub atol: f64,
}

/// Scratch vectors of one step handed to [`EmbeddedPair::step`].
pub(crate) struct StepBuffers<'a> {
    /// The stages; `k[0] = f(t, y)` on entry.
    pub k: &'a mut [Vec<f64>],
    pub tmp: &'a mut [f64],
    /// The new solution.
    pub ynew: &'a mut [f64],
    pub err: &'a mut [f64],
}

/// One explicit embedded pair.
pub(crate) trait EmbeddedPair {
    /// Number of stages.
    const STAGES: usize;
    /// Error order for Hairer's starting-step heuristic.
    const STARTING_ORDER: f64;
    /// `h rho(J)` above which an accepted step counts as limited by stability.
    const STIFF_H_RHO: f64;
    /// The stages of one step `at` from (t, y); the solution into `b.ynew`; returns the scaled
    /// error norm (1 = at the tolerance).
    fn step(sys: &mut dyn OdeSystem, at: Step, y: &[f64], b: &mut StepBuffers, state: &mut IntegratorState) -> Result<f64, SolverError>;
    /// `f(t, y)` of the accepted solution into `k[0]` (first same as last: a copy of the last
    /// stage, or a new evaluation).
    fn first_stage(sys: &mut dyn OdeSystem, t: f64, y: &[f64], k: &mut [Vec<f64>], state: &mut IntegratorState) -> Result<(), SolverError>;
    /// Step factor after an accepted step with error `err` (previous accepted error
    /// `err_prev`), already clamped.
    fn accept_factor(err: f64, err_prev: f64) -> f64;
    /// Step factor after a rejected step with error `err`.
    fn reject_factor(err: f64) -> f64;
}

/// Stage `s` of an explicit pair: `k[s] = f(t_s, y + h sum_j a[j] k[j])` over the stages
/// already computed (`a` is row `s` of the Butcher matrix, `s` entries); the argument is left in
/// `b.tmp`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn stage(
    sys: &mut dyn OdeSystem,
    t_s: f64,
    y: &[f64],
    h: f64,
    a: &[f64],
    b: &mut StepBuffers,
    s: usize,
    state: &mut IntegratorState,
) -> Result<(), SolverError> {
    for i in 0..y.len() {
        let mut acc = 0.0;
        for (j, aj) in a.iter().enumerate() {
            acc += aj * b.k[j][i];
        }
        b.tmp[i] = y[i] + h * acc;
    }
    let (_, todo) = b.k.split_at_mut(s);
    eval(sys, t_s, b.tmp, &mut todo[0], state)
}

/// Advance from `t` to `t_end` exactly with the pair `P`, error control `rtol`, `atol`. With
/// `detect_stiffness`, return [`Outcome::Stiff`] as soon as the accepted steps are found
/// limited by stability (`h rho(J) > P::STIFF_H_RHO` on consecutive checks).
#[allow(clippy::too_many_arguments)]
pub(crate) fn advance<P: EmbeddedPair>(
    sys: &mut dyn OdeSystem,
    t: &mut f64,
    y: &mut [f64],
    t_end: f64,
    rtol: f64,
    atol: f64,
    detect_stiffness: bool,
    buf: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<Outcome, SolverError> {
    if t_end <= *t {
        return Ok(Outcome::Done);
    }
    let (k, rest) = buf.split_at_mut(P::STAGES);
    let (tmp, rest) = rest.split_first_mut().expect("buffers for the pair");
    let (ynew, rest) = rest.split_first_mut().expect("buffers for the pair");
    let (err_v, rest) = rest.split_first_mut().expect("buffers for the pair");
    eval(sys, *t, y, &mut k[0], state)?;
    let mut h = state.h_next;
    if !(h > 0.0 && h.is_finite()) {
        h = initial_step(sys, *t, y, &k[0], P::STARTING_ORDER, rtol, atol, rest, state)?;
    }
    let mut steps = 0u64;
    let mut last_rejected = false;
    loop {
        let remaining = t_end - *t;
        if at_end(remaining, t_end) {
            *t = t_end;
            return Ok(Outcome::Done);
        }
        steps += 1;
        if steps > MAX_STEPS_PER_CALL {
            return Err(SolverError::TooManySteps { t: *t, max_steps: MAX_STEPS_PER_CALL });
        }
        let (h_step, hit_end) = clip_step(h, remaining);
        if h_step <= 1e-14 * t.abs().max(1.0) {
            return Err(SolverError::StepUnderflow { t: *t, h: h_step });
        }
        let mut b = StepBuffers { k: &mut *k, tmp: &mut tmp[..], ynew: &mut ynew[..], err: &mut err_v[..] };
        let err = P::step(sys, Step { t: *t, h: h_step, rtol, atol }, y, &mut b, state)?;
        if !err.is_finite() {
            // A hard rejection (a stage was NaN or infinite): shrink strongly.
            state.stats.rejected += 1;
            h = h_step * 0.1;
            last_rejected = true;
            continue;
        }
        if err > 1.0 {
            state.stats.rejected += 1;
            h = h_step * P::reject_factor(err);
            last_rejected = true;
            continue;
        }
        state.stats.accepted += 1;
        *t = if hit_end { t_end } else { *t + h_step };
        y.copy_from_slice(ynew);
        P::first_stage(sys, *t, y, k, state)?;
        let stiff = detect_stiffness && super::stiffness_check(sys, *t, y, &k[0], h_step, P::STIFF_H_RHO, rest, state)?;
        let err_prev = if state.err_prev > 0.0 { state.err_prev } else { 1e-4 };
        let mut fac = P::accept_factor(err, err_prev);
        state.err_prev = err.max(1e-4);
        if last_rejected {
            fac = fac.min(1.0);
        }
        let h_new = h_step * fac;
        // Keep the natural step for the next call if this one was cut to hit t_end.
        h = if hit_end && h_step < h && fac >= 1.0 { h.max(h_new) } else { h_new };
        last_rejected = false;
        state.h_next = h;
        if stiff && !at_end(t_end - *t, t_end) {
            return Ok(Outcome::Stiff);
        }
    }
}
