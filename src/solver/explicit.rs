//! The step loop shared by the explicit embedded Runge-Kutta pairs (DOPRI5, DOP853): warm
//! continuation from the last step, step-count and underflow limits, rejection of non-finite
//! errors, acceptance with FSAL, the continuous output of the step that reaches the target,
//! the optional stiffness check of `auto`, and the PI step-size controller (Hairer, Norsett &
//! Wanner, Solving ODEs I, II.4-6). Each pair supplies its stages, its error norm, its
//! continuous output and its controller constants through [`EmbeddedPair`].

use super::{eval, initial_step, needs_dense, reaches, DenseOutput, IntegratorState, LastStep, OdeSystem, SolverError, MAX_STEPS_PER_CALL};

/// How a call ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// `t_end` reached.
    Done,
    /// Stiffness detected (only when detection is on) at the end of the last step, which may
    /// lie before `t_end`.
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
    /// `f(t, y)` of the accepted solution into `f` (first same as last: a copy of the last
    /// stage, or a new evaluation); the stages `k` are those of the step.
    fn end_stage(
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        k: &[Vec<f64>],
        f: &mut [f64],
        state: &mut IntegratorState,
    ) -> Result<(), SolverError>;
    /// The continuous output of the accepted step `at` from `y0` to `y1` with stages `k` and
    /// `f1 = f(t + h, y1)` into `out`; `extra` are 3 scratch vectors, `tmp` one.
    #[allow(clippy::too_many_arguments)]
    fn dense(
        sys: &mut dyn OdeSystem,
        at: Step,
        y0: &[f64],
        y1: &[f64],
        k: &[Vec<f64>],
        f1: &[f64],
        extra: &mut [Vec<f64>],
        tmp: &mut [f64],
        out: &mut DenseOutput,
        state: &mut IntegratorState,
    ) -> Result<(), SolverError>;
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

/// Take steps with the pair `P`, error control `rtol`, `atol`, from the last step in the state
/// (or, without one, from (t, y) with a new first stage) until one reaches `t_end`; that step
/// is left in `state.step`, with its continuous output when `t_end` lies inside it. Steps are
/// never cut to `t_end`, so the steps taken do not depend on where the calls end. With
/// `detect_stiffness`, return [`Outcome::Stiff`] as soon as the accepted steps are found
/// limited by stability (`h rho(J) > P::STIFF_H_RHO` on consecutive checks).
#[allow(clippy::too_many_arguments)]
pub(crate) fn advance<P: EmbeddedPair>(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    t_end: f64,
    rtol: f64,
    atol: f64,
    detect_stiffness: bool,
    buf: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<Outcome, SolverError> {
    let (k, rest) = buf.split_at_mut(P::STAGES);
    let (tmp, rest) = rest.split_first_mut().expect("buffers for the pair");
    let (ynew, rest) = rest.split_first_mut().expect("buffers for the pair");
    let (err_v, rest) = rest.split_first_mut().expect("buffers for the pair");
    let (f1, rest) = rest.split_first_mut().expect("buffers for the pair");
    // The start, and the memory of the last step's vectors for this call's last step.
    let cold = state.step.is_none();
    let (mut ti, mut yi, mut f_end, mut dense_mem) = match state.step.take() {
        Some(last) => {
            k[0].copy_from_slice(&last.f);
            (last.t, last.y, last.f, last.dense)
        }
        None => {
            eval(sys, t, y, &mut k[0], state)?;
            (t, y.to_vec(), vec![0.0; y.len()], None)
        }
    };
    let mut h = state.h_next;
    if !(h > 0.0 && h.is_finite()) {
        h = initial_step(sys, ti, &yi, &k[0], P::STARTING_ORDER, rtol, atol, rest, state)?;
    } else if cold {
        // A start after a jump or a change of the system: the step kept from before is the
        // first guess, at most the span of this call (the old one may be far too long now).
        h = h.min(t_end - t);
    }
    let mut steps = 0u64;
    let mut last_rejected = false;
    loop {
        steps += 1;
        if steps > MAX_STEPS_PER_CALL {
            return Err(SolverError::TooManySteps { t: ti, max_steps: MAX_STEPS_PER_CALL });
        }
        if h <= 1e-14 * ti.abs().max(1.0) {
            return Err(SolverError::StepUnderflow { t: ti, h });
        }
        let at = Step { t: ti, h, rtol, atol };
        let mut b = StepBuffers { k: &mut *k, tmp: &mut tmp[..], ynew: &mut ynew[..], err: &mut err_v[..] };
        let err = P::step(sys, at, &yi, &mut b, state)?;
        if !err.is_finite() {
            // A hard rejection (a stage was NaN or infinite): shrink strongly.
            state.stats.rejected += 1;
            h *= 0.1;
            last_rejected = true;
            continue;
        }
        if err > 1.0 {
            state.stats.rejected += 1;
            h *= P::reject_factor(err);
            last_rejected = true;
            continue;
        }
        state.stats.accepted += 1;
        let t_new = ti + h;
        P::end_stage(sys, t_new, ynew, k, f1, state)?;
        let reached = reaches(t_new, t_end);
        let dense = if reached && needs_dense(t_new, t_end) {
            let mut d = dense_mem.take().unwrap_or_default();
            P::dense(sys, at, &yi, ynew, k, f1, rest, tmp, &mut d, state)?;
            Some(d)
        } else {
            None
        };
        ti = t_new;
        yi.copy_from_slice(ynew);
        k[0].copy_from_slice(f1);
        let stiff = detect_stiffness && super::stiffness_check(sys, ti, &yi, &k[0], h, P::STIFF_H_RHO, rest, state)?;
        let err_prev = if state.err_prev > 0.0 { state.err_prev } else { 1e-4 };
        let mut fac = P::accept_factor(err, err_prev);
        state.err_prev = err.max(1e-4);
        if last_rejected {
            fac = fac.min(1.0);
        }
        h *= fac;
        last_rejected = false;
        state.h_next = h;
        if reached || stiff {
            f_end.copy_from_slice(&k[0]);
            state.step = Some(LastStep { t: ti, y: yi, f: f_end, dense });
            return Ok(if stiff { Outcome::Stiff } else { Outcome::Done });
        }
    }
}
