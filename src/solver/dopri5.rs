//! Dormand-Prince 5(4) embedded pair with FSAL, a PI step-size controller (Hairer, Norsett &
//! Wanner, Solving ODEs I, II.4-5) and optional stiffness detection (see
//! [`super::stiffness_check`]).

use super::{at_end, clip_step, error_norm, eval, initial_step, IntegratorState, OdeSystem, SolverError, MAX_STEPS_PER_CALL};

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// Fifth-order solution minus fourth-order embedded solution.
const E: [f64; 7] = [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

/// `h rho(J)` above which an accepted step counts as limited by stability. The DOPRI5
/// stability region reaches about 3.3 on the negative real axis; on the pipe at N = 12 the
/// step controller settles at h rho ~ 1.9 (measured), well inside, so the threshold is 1.5.
/// (Hairer's estimate `h |k7 - k6| / |y7 - y6| > 3.25` was tried first: its median there is
/// 1.07, it never fires.)
pub const STIFF_H_RHO: f64 = 1.5;

/// How a call ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// `t_end` reached.
    Done,
    /// Stiffness detected at the returned `t` (only when detection is on); `t < t_end`.
    Stiff,
}

/// Advance from `t` to `t_end` exactly, with error control `rtol`, `atol` (mixed, RMS norm).
/// With `detect_stiffness`, return [`Outcome::Stiff`] as soon as the accepted steps are found
/// limited by stability (`h rho(J) > STIFF_H_RHO` on consecutive checks).
#[allow(clippy::too_many_arguments)]
pub fn advance(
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
    let n = y.len();
    if t_end <= *t {
        return Ok(Outcome::Done);
    }
    let (k, rest) = buf.split_at_mut(7);
    let (tmp, rest) = rest.split_first_mut().unwrap();
    let (ynew, rest) = rest.split_first_mut().unwrap();
    let (err_v, rest) = rest.split_first_mut().unwrap();
    eval(sys, *t, y, &mut k[0], state)?;
    let mut h = state.h_next;
    if !(h > 0.0 && h.is_finite()) {
        h = initial_step(sys, *t, y, &k[0], 4.0, rtol, atol, rest, state)?;
    }
    let mut err_prev: f64 = if state.err_prev > 0.0 { state.err_prev } else { 1e-4 };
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
        for s in 1..7 {
            for i in 0..n {
                let mut acc = 0.0;
                for j in 0..s {
                    acc += A[s][j] * k[j][i];
                }
                tmp[i] = y[i] + h_step * acc;
            }
            let (_, todo) = k.split_at_mut(s);
            eval(sys, *t + C[s] * h_step, tmp, &mut todo[0], state)?;
            if s == 6 {
                ynew.copy_from_slice(tmp);
            }
        }
        for i in 0..n {
            let mut e = 0.0;
            for s in 0..7 {
                e += E[s] * k[s][i];
            }
            err_v[i] = h_step * e;
        }
        let err = error_norm(err_v, y, ynew, rtol, atol);
        if !err.is_finite() {
            // A hard rejection: shrink strongly.
            state.stats.rejected += 1;
            h = h_step * 0.1;
            last_rejected = true;
            continue;
        }
        if err <= 1.0 {
            state.stats.accepted += 1;
            *t = if hit_end { t_end } else { *t + h_step };
            y.copy_from_slice(ynew);
            let (first, rest6) = k.split_at_mut(1);
            first[0].copy_from_slice(&rest6[5]);
            let stiff = detect_stiffness && super::stiffness_check(sys, *t, y, &k[0], h_step, STIFF_H_RHO, rest, state)?;
            // PI controller (Gustafsson), exponents 0.7/5 and 0.4/5.
            let mut fac = 0.9 * err.max(1e-10).powf(-0.14) * err_prev.powf(0.08);
            fac = fac.clamp(0.2, 5.0);
            if last_rejected {
                fac = fac.min(1.0);
            }
            err_prev = err.max(1e-4);
            let h_new = h_step * fac;
            // Keep the natural step for the next call if this one was cut to hit t_end.
            h = if hit_end && h_step < h && fac >= 1.0 { h.max(h_new) } else { h_new };
            last_rejected = false;
            state.h_next = h;
            state.err_prev = err_prev;
            if stiff && !at_end(t_end - *t, t_end) {
                return Ok(Outcome::Stiff);
            }
        } else {
            state.stats.rejected += 1;
            h = h_step * (0.9 * err.powf(-0.2)).max(0.2);
            last_rejected = true;
        }
    }
}
