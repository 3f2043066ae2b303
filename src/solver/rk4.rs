//! Classical fourth-order Runge-Kutta (the paper's integrator), with the interval split into
//! equal steps no longer than the requested step.

use super::{eval, IntegratorState, OdeSystem, SolverError, MAX_STEPS_PER_CALL};

/// Advance from `t` to `t_end` in `ceil((t_end - t) / max_step)` equal RK4 steps.
pub fn advance(
    sys: &mut dyn OdeSystem,
    t: &mut f64,
    y: &mut [f64],
    t_end: f64,
    max_step: f64,
    buf: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<(), SolverError> {
    let span = t_end - *t;
    if span <= 0.0 {
        return Ok(());
    }
    let steps = ((span / max_step) * (1.0 - 1e-12)).ceil().max(1.0);
    if steps > MAX_STEPS_PER_CALL as f64 {
        return Err(SolverError::TooManySteps { t: *t, max_steps: MAX_STEPS_PER_CALL });
    }
    let steps = steps as u64;
    let h = span / steps as f64;
    let n = y.len();
    let (k, rest) = buf.split_at_mut(4);
    let tmp = &mut rest[0];
    let t0 = *t;
    for s in 0..steps {
        let ts = t0 + s as f64 * h;
        eval(sys, ts, y, &mut k[0], state)?;
        for i in 0..n {
            tmp[i] = y[i] + 0.5 * h * k[0][i];
        }
        eval(sys, ts + 0.5 * h, tmp, &mut k[1], state)?;
        for i in 0..n {
            tmp[i] = y[i] + 0.5 * h * k[1][i];
        }
        eval(sys, ts + 0.5 * h, tmp, &mut k[2], state)?;
        for i in 0..n {
            tmp[i] = y[i] + h * k[2][i];
        }
        eval(sys, ts + h, tmp, &mut k[3], state)?;
        for i in 0..n {
            y[i] += h / 6.0 * (k[0][i] + 2.0 * (k[1][i] + k[2][i]) + k[3][i]);
        }
        if y.iter().any(|v| !v.is_finite()) {
            *t = ts + h;
            return Err(SolverError::NonFinite { t: *t });
        }
        state.stats.accepted += 1;
    }
    *t = t_end;
    Ok(())
}
