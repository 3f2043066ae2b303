//! Dormand-Prince 8(5,3): the explicit Runge-Kutta method of order 8 with Hairer's combined
//! 5th/3rd-order error estimator (Hairer, Norsett & Wanner, Solving ODEs I, II.10; the
//! DOP853 code), 12 stages with FSAL, for tight tolerances.

use super::explicit::{stage, EmbeddedPair, Step, StepBuffers};
use super::{eval, IntegratorState, OdeSystem, SolverError};

const S: usize = 12;
/// PI exponent of the step-size controller (Hairer's beta).
const BETA: f64 = 0.04;
/// `h rho(J)` above which an accepted step counts as limited by stability: DOP853's
/// stability region reaches about 6.1 on the negative real axis; the same fraction of it as
/// DOPRI5's threshold (1.5 of 3.3).
pub const STIFF_H_RHO: f64 = 2.8;

const C: [f64; S] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
];

const A: [[f64; S]; S] = [
    [0.0; S],
    [5.26001519587677318785587544488e-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [2.95875854768068491816892993775e-2, 0.0, 8.87627564304205475450678981324e-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [
        2.41365134159266685502369798665e-1,
        0.0,
        -8.84549479328286085344864962717e-1,
        9.24834003261792003115737966543e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7037037037037037037037037037e-2,
        0.0,
        0.0,
        1.70828608729473871279604482173e-1,
        1.25467687566822425016691814123e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7109375e-2,
        0.0,
        0.0,
        1.70252211019544039314978060272e-1,
        6.02165389804559606850219397283e-2,
        -1.7578125e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.70920001185047927108779319836e-2,
        0.0,
        0.0,
        1.70383925712239993810214054705e-1,
        1.07262030446373284651809199168e-1,
        -1.53194377486244017527936158236e-2,
        8.27378916381402288758473766002e-3,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        6.24110958716075717114429577812e-1,
        0.0,
        0.0,
        -3.36089262944694129406857109825,
        -8.68219346841726006818189891453e-1,
        2.75920996994467083049415600797e1,
        2.01540675504778934086186788979e1,
        -4.34898841810699588477366255144e1,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        4.77662536438264365890433908527e-1,
        0.0,
        0.0,
        -2.48811461997166764192642586468,
        -5.90290826836842996371446475743e-1,
        2.12300514481811942347288949897e1,
        1.52792336328824235832596922938e1,
        -3.32882109689848629194453265587e1,
        -2.03312017085086261358222928593e-2,
        0.0,
        0.0,
        0.0,
    ],
    [
        -9.3714243008598732571704021658e-1,
        0.0,
        0.0,
        5.18637242884406370830023853209,
        1.09143734899672957818500254654,
        -8.14978701074692612513997267357,
        -1.85200656599969598641566180701e1,
        2.27394870993505042818970056734e1,
        2.49360555267965238987089396762,
        -3.0467644718982195003823669022,
        0.0,
        0.0,
    ],
    [
        2.27331014751653820792359768449,
        0.0,
        0.0,
        -1.05344954667372501984066689879e1,
        -2.00087205822486249909675718444,
        -1.79589318631187989172765950534e1,
        2.79488845294199600508499808837e1,
        -2.85899827713502369474065508674,
        -8.87285693353062954433549289258,
        1.23605671757943030647266201528e1,
        6.43392746015763530355970484046e-1,
        0.0,
    ],
];

/// Weights of the 8th-order solution.
const B: [f64; S] = [
    5.42937341165687622380535766363e-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.45031289275240888144113950566,
    1.89151789931450038304281599044,
    -5.8012039600105847814672114227,
    3.1116436695781989440891606237e-1,
    -1.52160949662516078556178806805e-1,
    2.01365400804030348374776537501e-1,
    4.47106157277725905176885569043e-2,
];

/// B minus the weights of the 3rd-order embedded solution (nonzero entries 0, 8, 11 of
/// `bhh`), applied to the stages.
const BHH: [(usize, f64); 3] =
    [(0, 0.244094488188976377952755905512), (8, 0.733846688281611857341361741547), (11, 0.220588235294117647058823529412e-1)];

/// 8th-order solution minus the 5th-order embedded solution.
const E5: [f64; S] = [
    0.1312004499419488073250102996e-1,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e1,
    -0.4957589496572501915214079952,
    0.1664377182454986536961530415e1,
    -0.3503288487499736816886487290,
    0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1,
];

/// The Dormand-Prince 8(5,3) pair for the shared step loop of [`super::explicit`].
pub(crate) struct Dop853;

impl EmbeddedPair for Dop853 {
    const STAGES: usize = S;
    const STARTING_ORDER: f64 = 7.0;
    const STIFF_H_RHO: f64 = STIFF_H_RHO;

    /// Hairer's combined estimator `err5^2 / sqrt(err5^2 + 0.01 err3^2)`, RMS norm.
    fn step(sys: &mut dyn OdeSystem, at: Step, y: &[f64], b: &mut StepBuffers, state: &mut IntegratorState) -> Result<f64, SolverError> {
        let Step { t, h, rtol, atol } = at;
        let n = y.len();
        for s in 1..S {
            stage(sys, t + C[s] * h, y, h, &A[s][..s], b, s, state)?;
        }
        let (mut e5, mut e3) = (0.0, 0.0);
        for i in 0..n {
            let mut acc = 0.0;
            let mut a5 = 0.0;
            for s in 0..S {
                acc += B[s] * b.k[s][i];
                a5 += E5[s] * b.k[s][i];
            }
            let mut a3 = acc;
            for &(s, bh) in &BHH {
                a3 -= bh * b.k[s][i];
            }
            b.ynew[i] = y[i] + h * acc;
            let sc = atol + rtol * y[i].abs().max(b.ynew[i].abs());
            e5 += (a5 / sc).powi(2);
            e3 += (a3 / sc).powi(2);
        }
        Ok(if e5 == 0.0 && e3 == 0.0 { 0.0 } else { h * e5 / (n as f64 * (e5 + 0.01 * e3)).sqrt() })
    }

    fn first_stage(sys: &mut dyn OdeSystem, t: f64, y: &[f64], k: &mut [Vec<f64>], state: &mut IntegratorState) -> Result<(), SolverError> {
        // FSAL: f(t + h, y_new) is the first stage of the next step.
        eval(sys, t, y, &mut k[0], state)
    }

    fn accept_factor(err: f64, err_prev: f64) -> f64 {
        // PI controller with Hairer's beta = 0.04 (measured: fewer rejections and RHS calls on
        // the limit cycle than the plain controller).
        (0.9 * err.max(1e-12).powf(-1.0 / 8.0 + 0.2 * BETA) * err_prev.powf(BETA)).clamp(0.333, 6.0)
    }

    fn reject_factor(err: f64) -> f64 {
        (0.9 * err.powf(-1.0 / 8.0)).max(0.333)
    }
}
