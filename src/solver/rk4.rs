//! Classical fourth-order Runge-Kutta (the paper's integrator) with a fixed step, kept warm
//! across calls: the steps run on from the last one whatever the calls' ends, which are served
//! by the cubic Hermite interpolant of the step they fall in (from y and f at both ends; f at
//! the end is the next step's first stage, so it costs nothing). A stability check: at a
//! (re)start and every [`CHECK_EVERY`] steps the spectral radius of the Jacobian is estimated
//! by a few power iterations on finite-difference directional derivatives, and a step past
//! RK4's stability interval stops with [`SolverError::Unstable`] instead of producing garbage.

use super::{eval, needs_dense, reaches, DenseOutput, IntegratorState, LastStep, OdeSystem, SolverError, MAX_STEPS_PER_CALL};

/// RK4's stability interval: about 2.785 on the negative real axis and 2.828 on the
/// imaginary axis; steps with `h rho(J)` above this limit are refused.
pub const STABILITY_LIMIT: f64 = 2.9;
/// Power iterations of the spectral-radius estimate (one right-hand-side call each).
pub const POWER_ITERATIONS: usize = 8;
/// Steps between two stability checks (besides the one at each start).
pub const CHECK_EVERY: u64 = 50;

/// Take RK4 steps of exactly `step` from the last step in the state (or from (t, y) with a new
/// first stage) until one reaches `t_end`; that step is left in `state.step`, with its
/// interpolant when `t_end` lies inside it.
pub fn advance(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    t_end: f64,
    step: f64,
    buf: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<(), SolverError> {
    let h = step;
    let n = y.len();
    let (k, rest) = buf.split_at_mut(4);
    let (tmp, rest) = rest.split_first_mut().expect("buffers for RK4");
    let (ynew, rest) = rest.split_first_mut().expect("buffers for RK4");
    let (f1, rest) = rest.split_first_mut().expect("buffers for RK4");
    let (mut ti, mut yi, mut f_end, mut dense_mem, mut check) = match state.step.take() {
        Some(last) => {
            k[0].copy_from_slice(&last.f);
            (last.t, last.y, last.f, last.dense, false)
        }
        None => {
            eval(sys, t, y, &mut k[0], state)?;
            (t, y.to_vec(), vec![0.0; n], None, true)
        }
    };
    let steps = ((t_end - ti) / h).ceil().max(1.0);
    if steps > MAX_STEPS_PER_CALL as f64 {
        return Err(SolverError::TooManySteps { t: ti, max_steps: MAX_STEPS_PER_CALL });
    }
    loop {
        if check || state.stats.accepted.is_multiple_of(CHECK_EVERY) {
            let rho = spectral_radius(sys, ti, &yi, &k[0], rest, state)?;
            if h * rho > STABILITY_LIMIT {
                return Err(SolverError::Unstable { t: ti, h, h_rho: h * rho, limit: STABILITY_LIMIT, h_max: 2.78 / rho });
            }
            check = false;
        }
        for i in 0..n {
            tmp[i] = yi[i] + 0.5 * h * k[0][i];
        }
        eval(sys, ti + 0.5 * h, tmp, &mut k[1], state)?;
        for i in 0..n {
            tmp[i] = yi[i] + 0.5 * h * k[1][i];
        }
        eval(sys, ti + 0.5 * h, tmp, &mut k[2], state)?;
        for i in 0..n {
            tmp[i] = yi[i] + h * k[2][i];
        }
        eval(sys, ti + h, tmp, &mut k[3], state)?;
        for i in 0..n {
            ynew[i] = yi[i] + h / 6.0 * (k[0][i] + 2.0 * (k[1][i] + k[2][i]) + k[3][i]);
        }
        let t_new = ti + h;
        if ynew.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::NonFinite { t: t_new });
        }
        state.stats.accepted += 1;
        eval(sys, t_new, ynew, f1, state)?;
        let reached = reaches(t_new, t_end);
        let dense = (reached && needs_dense(t_new, t_end)).then(|| {
            let mut d = dense_mem.take().unwrap_or_default();
            hermite(ti, h, &yi, ynew, &k[0], f1, &mut d);
            d
        });
        ti = t_new;
        yi.copy_from_slice(ynew);
        k[0].copy_from_slice(f1);
        if reached {
            f_end.copy_from_slice(&k[0]);
            state.step = Some(LastStep { t: ti, y: yi, f: f_end, dense });
            return Ok(());
        }
    }
}

/// The cubic Hermite interpolant of a step of length h from (t0, y0, f0) to (y1, f1), in the
/// nested form of [`DenseOutput`], into `out`.
fn hermite(t0: f64, h: f64, y0: &[f64], y1: &[f64], f0: &[f64], f1: &[f64], out: &mut DenseOutput) {
    out.reset(t0, h, y0, 3);
    let coef = &mut out.coef;
    for i in 0..y0.len() {
        let ydiff = y1[i] - y0[i];
        let bspl = h * f0[i] - ydiff;
        coef[0][i] = ydiff;
        coef[1][i] = bspl;
        coef[2][i] = ydiff - h * f1[i] - bspl;
    }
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
