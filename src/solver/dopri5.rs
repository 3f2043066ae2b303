//! Dormand-Prince 5(4) embedded pair with FSAL, a PI step-size controller (Hairer, Norsett &
//! Wanner, Solving ODEs I, II.4-5), Hairer's fourth-order continuous output (II.6) and
//! optional stiffness detection (see [`super::stiffness_check`]).

use super::explicit::{stage, EmbeddedPair, Step, StepBuffers};
use super::{error_norm, DenseOutput, IntegratorState, OdeSystem, SolverError};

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

/// Coefficients of the continuous extension (Hairer's D1, D3..D7; stage 2 has none).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// `h rho(J)` above which an accepted step counts as limited by stability. The DOPRI5
/// stability region reaches about 3.3 on the negative real axis; on the pipe at N = 12 the
/// step controller settles at h rho ~ 1.9 (measured), well inside, so the threshold is 1.5.
/// (Hairer's estimate `h |k7 - k6| / |y7 - y6| > 3.25` was tried first: its median there is
/// 1.07, it never fires.)
pub const STIFF_H_RHO: f64 = 1.5;

/// The Dormand-Prince 5(4) pair for the shared step loop of [`super::explicit`].
pub(crate) struct Dopri5;

impl EmbeddedPair for Dopri5 {
    const STAGES: usize = 7;
    const STARTING_ORDER: f64 = 4.0;
    const STIFF_H_RHO: f64 = STIFF_H_RHO;

    fn step(sys: &mut dyn OdeSystem, at: Step, y: &[f64], b: &mut StepBuffers, state: &mut IntegratorState) -> Result<f64, SolverError> {
        let Step { t, h, rtol, atol } = at;
        let n = y.len();
        for s in 1..7 {
            stage(sys, t + C[s] * h, y, h, &A[s][..s], b, s, state)?;
            if s == 6 {
                b.ynew.copy_from_slice(b.tmp);
            }
        }
        for i in 0..n {
            let mut e = 0.0;
            for s in 0..7 {
                e += E[s] * b.k[s][i];
            }
            b.err[i] = h * e;
        }
        Ok(error_norm(b.err, y, b.ynew, rtol, atol))
    }

    fn end_stage(
        _sys: &mut dyn OdeSystem,
        _t: f64,
        _y: &[f64],
        k: &[Vec<f64>],
        f: &mut [f64],
        _state: &mut IntegratorState,
    ) -> Result<(), SolverError> {
        // FSAL: the seventh stage was evaluated at (t + h, y_new).
        f.copy_from_slice(&k[6]);
        Ok(())
    }

    /// Hairer's fourth-order continuous extension (the DOPRI5 code's CONTD5), free: from the
    /// stages and f1.
    fn dense(
        _sys: &mut dyn OdeSystem,
        at: Step,
        y0: &[f64],
        y1: &[f64],
        k: &[Vec<f64>],
        f1: &[f64],
        _extra: &mut [Vec<f64>],
        _tmp: &mut [f64],
        out: &mut DenseOutput,
        _state: &mut IntegratorState,
    ) -> Result<(), SolverError> {
        let h = at.h;
        out.reset(at.t, h, y0, 4);
        let coef = &mut out.coef;
        for i in 0..y0.len() {
            let ydiff = y1[i] - y0[i];
            let bspl = h * k[0][i] - ydiff;
            coef[0][i] = ydiff;
            coef[1][i] = bspl;
            coef[2][i] = ydiff - h * f1[i] - bspl;
            coef[3][i] = h * (D[0] * k[0][i] + D[2] * k[2][i] + D[3] * k[3][i] + D[4] * k[4][i] + D[5] * k[5][i] + D[6] * f1[i]);
        }
        Ok(())
    }

    fn accept_factor(err: f64, err_prev: f64) -> f64 {
        // PI controller (Gustafsson), exponents 0.7/5 and 0.4/5.
        (0.9 * err.max(1e-10).powf(-0.14) * err_prev.powf(0.08)).clamp(0.2, 5.0)
    }

    fn reject_factor(err: f64) -> f64 {
        (0.9 * err.powf(-0.2)).max(0.2)
    }
}
