//! Classical fourth-order Runge-Kutta (the paper's integrator), with the interval split into
//! equal steps no longer than the requested step, and a stability check: at the start of
//! each call the spectral radius of the Jacobian is estimated by a few power iterations on
//! finite-difference directional derivatives, and a step past RK4's stability interval stops
//! with [`SolverError::Unstable`] instead of producing garbage.

use super::{eval, IntegratorState, OdeSystem, SolverError, MAX_STEPS_PER_CALL};

/// RK4's stability interval: about 2.785 on the negative real axis and 2.828 on the
/// imaginary axis; steps with `h rho(J)` above this limit are refused.
pub const STABILITY_LIMIT: f64 = 2.9;
/// Power iterations of the spectral-radius estimate (one right-hand-side call each).
pub const POWER_ITERATIONS: usize = 8;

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
    let (tmp, rest) = rest.split_first_mut().unwrap();
    let t0 = *t;
    eval(sys, t0, y, &mut k[0], state)?;
    let rho = spectral_radius(sys, t0, y, &k[0], rest, state)?;
    if h * rho > STABILITY_LIMIT {
        return Err(SolverError::Unstable { t: t0, h, h_rho: h * rho, limit: STABILITY_LIMIT, h_max: 2.78 / rho });
    }
    for s in 0..steps {
        let ts = t0 + s as f64 * h;
        if s > 0 {
            eval(sys, ts, y, &mut k[0], state)?;
        }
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

/// Spectral radius of `df/dy` at (t, y) by power iteration on directional finite
/// differences `J v ~ (f(y + eps v) - f(y)) / eps` ([`POWER_ITERATIONS`] right-hand-side
/// calls). The growth over two iterations is used, `|lambda| ~ sqrt(|J^2 v| / |v|)`, which
/// converges also when the dominant eigenvalues are a complex pair. `scratch` needs 3 vectors.
pub fn spectral_radius(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    f: &[f64],
    scratch: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<f64, SolverError> {
    let n = y.len();
    let (v, rest) = scratch.split_first_mut().unwrap();
    let (yp, rest) = rest.split_first_mut().unwrap();
    let fp = &mut rest[0];
    // A deterministic start with weight on every component.
    for i in 0..n {
        v[i] = 1.0 + 0.1 * i as f64 * if i % 2 == 0 { 1.0 } else { -1.0 };
    }
    let norm = |x: &[f64]| x.iter().map(|a| a * a).sum::<f64>().sqrt();
    let nv = norm(v);
    v.iter_mut().for_each(|a| *a /= nv);
    let ny = norm(y);
    let mut growth = [0.0f64; 2];
    for it in 0..POWER_ITERATIONS {
        let eps = f64::EPSILON.sqrt() * (1.0 + ny);
        for i in 0..n {
            yp[i] = y[i] + eps * v[i];
        }
        eval(sys, t, yp, fp, state)?;
        for i in 0..n {
            v[i] = (fp[i] - f[i]) / eps;
        }
        let g = norm(v);
        if !g.is_finite() {
            return Ok(f64::INFINITY);
        }
        if g == 0.0 {
            return Ok(0.0);
        }
        v.iter_mut().for_each(|a| *a /= g);
        growth[it % 2] = g;
    }
    Ok((growth[0] * growth[1]).sqrt())
}
