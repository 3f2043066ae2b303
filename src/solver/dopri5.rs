//! Dormand-Prince 5(4) embedded pair with FSAL and a PI step-size controller
//! (Hairer, Norsett & Wanner, Solving ODEs I, II.4-5).

use super::{eval, IntegratorState, OdeSystem, SolverError, MAX_STEPS_PER_CALL};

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

/// Advance from `t` to `t_end` exactly, with error control `rtol`, `atol` (mixed, RMS norm).
#[allow(clippy::too_many_arguments)]
pub fn advance(
    sys: &mut dyn OdeSystem,
    t: &mut f64,
    y: &mut [f64],
    t_end: f64,
    rtol: f64,
    atol: f64,
    buf: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<(), SolverError> {
    let n = y.len();
    if t_end <= *t {
        return Ok(());
    }
    let (k, rest) = buf.split_at_mut(7);
    let (tmp, rest) = rest.split_first_mut().unwrap();
    let ynew = &mut rest[0];
    eval(sys, *t, y, &mut k[0], state)?;
    let mut h = state.h_next;
    if !(h > 0.0 && h.is_finite()) {
        h = initial_step(y, &k[0], rtol, atol);
    }
    let mut err_prev: f64 = 1e-4;
    let mut steps = 0u64;
    let mut last_rejected = false;
    loop {
        let remaining = t_end - *t;
        if remaining <= 1e-14 * t_end.abs().max(1.0) {
            *t = t_end;
            return Ok(());
        }
        steps += 1;
        if steps > MAX_STEPS_PER_CALL {
            return Err(SolverError::TooManySteps { t: *t, max_steps: MAX_STEPS_PER_CALL });
        }
        // Do not end a step just short of t_end.
        let mut h_step = h.min(remaining);
        let hit_end = h_step >= remaining * (1.0 - 1e-12) || remaining - h_step < 1e-3 * h_step;
        if hit_end {
            h_step = remaining;
        }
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
            let (done, todo) = k.split_at_mut(s);
            let _ = done;
            eval(sys, *t + C[s] * h_step, tmp, &mut todo[0], state)?;
            if s == 6 {
                ynew.copy_from_slice(tmp);
            }
        }
        let mut err = 0.0;
        for i in 0..n {
            let mut e = 0.0;
            for s in 0..7 {
                e += E[s] * k[s][i];
            }
            let sc = atol + rtol * y[i].abs().max(ynew[i].abs());
            err += (h_step * e / sc).powi(2);
        }
        let err = (err / n as f64).sqrt();
        if !err.is_finite() {
            // Treat as a hard rejection: shrink strongly.
            state.stats.rejected += 1;
            h = h_step * 0.1;
            last_rejected = true;
            continue;
        }
        if err <= 1.0 {
            state.stats.accepted += 1;
            *t = if hit_end { t_end } else { *t + h_step };
            y.copy_from_slice(ynew);
            let (first, rest) = k.split_at_mut(1);
            first[0].copy_from_slice(&rest[5]);
            // PI controller (Gustafsson), exponents 0.7/5 and 0.4/5.
            let mut fac = 0.9 * err.max(1e-10).powf(-0.14) * err_prev.powf(0.08);
            fac = fac.clamp(0.2, 5.0);
            if last_rejected {
                fac = fac.min(1.0);
            }
            err_prev = err.max(1e-4);
            // Keep the natural step for the next call if this one was cut to hit t_end.
            let h_nat = if hit_end { h.max(h_step) } else { h_step };
            h = h_nat * fac;
            last_rejected = false;
            state.h_next = h;
        } else {
            state.stats.rejected += 1;
            h = h_step * (0.9 * err.powf(-0.2)).max(0.2);
            last_rejected = true;
        }
    }
}

/// Hairer's starting-step heuristic from the size of y and y'.
fn initial_step(y: &[f64], f: &[f64], rtol: f64, atol: f64) -> f64 {
    let n = y.len() as f64;
    let (mut d0, mut d1) = (0.0, 0.0);
    for i in 0..y.len() {
        let sc = atol + rtol * y[i].abs();
        d0 += (y[i] / sc).powi(2);
        d1 += (f[i] / sc).powi(2);
    }
    let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
    let h = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
    h.clamp(1e-6, 0.1)
}
