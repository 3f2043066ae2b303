//! Integrators on the pipe (through `Simulation`, the FMU's code path): failure modes (RK4
//! past its stability limit, too-tight tolerance, theta beyond pi, v = 20 with N = 24), the
//! stiff switch of `auto` at N = 12, bit-identical save/restore across that
//! switch, and energy conservation with mu = 0, v = 0.

use magpipe::model::{Discretisation, Fidelity, Loads, Params};
use magpipe::simulation::{SimConfig, SimError, Simulation};
use magpipe::solver::{Method, SolverError};

const ALPHA: f64 = std::f64::consts::FRAC_PI_3;

fn sim(n: usize, method: Method, params: Params) -> Simulation {
    let cfg = SimConfig { params, disc: Discretisation::for_modes(n), fidelity: Fidelity::Exact, method, ..SimConfig::default() };
    Simulation::new(cfg).unwrap()
}

/// eta1 and theta1 every `dt` up to `t_end` under (v, P, alpha), from the straight pipe at rest.
fn trace(n: usize, method: Method, v: f64, p: f64, alpha: f64, t_end: f64, dt: f64) -> Result<(Vec<f64>, Vec<f64>, bool), SimError> {
    trace_from(n, method, v, p, alpha, t_end, dt, None)
}

#[allow(clippy::too_many_arguments)]
fn trace_from(
    n: usize,
    method: Method,
    v: f64,
    p: f64,
    alpha: f64,
    t_end: f64,
    dt: f64,
    q0: Option<&[f64]>,
) -> Result<(Vec<f64>, Vec<f64>, bool), SimError> {
    let mut s = sim(n, method, Params::PAPER);
    s.set_loads(v, p, alpha, false)?;
    if let Some(q0) = q0 {
        s.set_coordinates(q0, &vec![0.0; n])?;
    }
    let (mut eta, mut th) = (vec![], vec![]);
    for _ in 0..(t_end / dt).round() as usize {
        s.advance(dt)?;
        let tip = s.tip()?;
        assert!(tip.eta1.is_finite() && tip.theta1.is_finite());
        eta.push(tip.eta1);
        th.push(tip.theta1);
    }
    Ok((eta, th, s.state().integrator.stiff))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn rk4_past_its_stability_limit_at_n12_stops_with_unstable() {
    // Largest eigenvalue at N = 12 is about -9.3e3 (Kelvin-Voigt damping of mode 12), so
    // h = 0.01 gives h rho ~ 93 >> 2.8.
    let mut s = sim(12, Method::Rk4 { step: 0.01 }, Params::PAPER);
    s.set_loads(10.0, 10.0, ALPHA, false).unwrap();
    let before = s.state().clone();
    match s.advance(0.5) {
        Err(SimError::Solver(SolverError::Unstable { h_rho, h_max, .. })) => {
            assert!(h_rho > 50.0 && h_rho < 150.0, "h rho = {h_rho}");
            assert!(h_max > 1.5e-4 && h_max < 5e-4, "stable step = {h_max}");
        }
        other => panic!("expected Unstable, got {other:?}"),
    }
    assert_eq!(s.state(), &before, "a failed step leaves the state unchanged");
}

#[test]
fn tolerance_too_tight_for_double_precision_is_invalid_setting() {
    let cfg = SimConfig { method: Method::Dopri5 { rtol: 1e-16, atol: 1e-18 }, ..SimConfig::default() };
    assert!(matches!(Simulation::new(cfg), Err(SimError::Solver(SolverError::InvalidSetting(_)))));
    assert!(matches!(Method::from_settings(0, 1e-16, 0.01), Err(SolverError::InvalidSetting(_))));
}

#[test]
fn auto_switches_to_radau_at_n12_and_is_accurate() {
    // Scene (c) for 5 tau: auto at rtol 1e-6 against Radau at rtol 1e-10.
    let (e_ref, _, _) = trace(12, Method::Radau5 { rtol: 1e-10, atol: 1e-12 }, 10.0, 10.0, ALPHA, 5.0, 0.5).unwrap();
    let (e, _, stiff) = trace(12, Method::Auto { rtol: 1e-6, atol: 1e-8 }, 10.0, 10.0, ALPHA, 5.0, 0.5).unwrap();
    assert!(stiff, "auto must detect the stiffness of N = 12");
    let d = max_diff(&e, &e_ref);
    assert!(d < 1e-4, "auto vs reference: {d:.3e}");
    // At N = 3 the same scene is not stiff: auto stays explicit.
    let (_, _, stiff3) = trace(3, Method::Auto { rtol: 1e-6, atol: 1e-8 }, 10.0, 10.0, ALPHA, 5.0, 0.5).unwrap();
    assert!(!stiff3);
}

const _: () = assert!(magpipe::simulation::RESIDUAL_NEWTON_MIN_MODES <= 8, "the next test must run the residual path");

#[test]
fn radau_on_the_inertia_residual_agrees_with_an_explicit_method() {
    // From N = 6 on, Radau's Newton iterations use the inertia residual M(q)a + N instead of the
    // right-hand side (RESIDUAL_NEWTON_MIN_MODES); its reference here is DOP853, which never
    // uses it, on 3 tau of the N = 8 limit cycle (DOP853 stability-limited, but exact).
    let (e_ref, t_ref, _) = trace(8, Method::Dop853 { rtol: 1e-11, atol: 1e-13 }, 10.0, 10.0, ALPHA, 3.0, 0.25).unwrap();
    let (e, t, _) = trace(8, Method::Radau5 { rtol: 1e-8, atol: 1e-10 }, 10.0, 10.0, ALPHA, 3.0, 0.25).unwrap();
    let (de, dt) = (max_diff(&e, &e_ref), max_diff(&t, &t_ref));
    assert!(de < 1e-6 && dt < 1e-6, "Radau vs DOP853 at N = 8: eta1 {de:.3e}, theta1 {dt:.3e}");
}

#[test]
fn save_restore_is_bit_identical_across_the_stiff_switch() {
    let run = |restore_at: Option<usize>| {
        let mut s = sim(12, Method::Auto { rtol: 1e-6, atol: 1e-8 }, Params::PAPER);
        s.set_loads(10.0, 10.0, ALPHA, false).unwrap();
        let mut saved = None;
        for k in 0..8 {
            if Some(k) == restore_at {
                saved = Some(s.state().clone());
                // Scramble, then restore into a fresh simulation.
                let mut fresh = sim(12, Method::Auto { rtol: 1e-6, atol: 1e-8 }, Params::PAPER);
                fresh.restore(saved.clone().unwrap()).unwrap();
                s = fresh;
            }
            s.advance(0.25).unwrap();
        }
        (s.state().clone(), saved)
    };
    let (a, _) = run(None);
    let (b, saved) = run(Some(3));
    assert!(saved.unwrap().integrator.stiff, "the save point is after the switch");
    assert_eq!(a, b);
    let (c, saved) = run(Some(0));
    assert!(!saved.unwrap().integrator.stiff);
    assert_eq!(a, c);
}

#[test]
fn huge_deflection_beyond_pi_is_accurate() {
    // Released at rest curled past a half turn, q = (5, 0, 0) (theta1 = 5 rad), under the
    // field P = 10, alpha = pi/3 and gravity: it swings back through |theta1| = pi. Every
    // method within 1e-4 of Radau at rtol 1e-11 over 2 tau, sampled every 0.02.
    let q0 = [5.0, 0.0, 0.0];
    let (e_ref, th_ref, _) = trace_from(3, Method::Radau5 { rtol: 1e-11, atol: 1e-13 }, 0.0, 10.0, ALPHA, 2.0, 0.02, Some(&q0)).unwrap();
    let th_max = th_ref.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    assert!(th_max > std::f64::consts::PI, "theta1 reaches only {th_max}");
    for m in
        [Method::Auto { rtol: 1e-8, atol: 1e-10 }, Method::Dop853 { rtol: 1e-8, atol: 1e-10 }, Method::Radau5 { rtol: 1e-8, atol: 1e-10 }]
    {
        let (e, th, _) = trace_from(3, m, 0.0, 10.0, ALPHA, 2.0, 0.02, Some(&q0)).unwrap();
        let (de, dt) = (max_diff(&e, &e_ref), max_diff(&th, &th_ref));
        assert!(de < 1e-4 && dt < 1e-4, "{m:?}: eta1 {de:.2e}, theta1 {dt:.2e}");
    }
}

#[test]
fn far_above_critical_flow_with_many_modes_completes_accurately() {
    // v = 20, N = 24 (fastest eigenvalue ~ -1.5e5), 0.5 tau from the straight pipe.
    let t0 = std::time::Instant::now();
    let (e_ref, _, _) = trace(24, Method::Radau5 { rtol: 1e-8, atol: 1e-10 }, 20.0, 10.0, ALPHA, 0.5, 0.125).unwrap();
    let t1 = std::time::Instant::now();
    let (e, _, stiff) = trace(24, Method::Auto { rtol: 1e-6, atol: 1e-8 }, 20.0, 10.0, ALPHA, 0.5, 0.125).unwrap();
    eprintln!("N = 24: reference {:?}, auto {:?}", t1 - t0, t1.elapsed());
    assert!(stiff);
    let d = max_diff(&e, &e_ref);
    assert!(d < 1e-4, "auto vs reference at v = 20, N = 24: {d:.3e}");
}

#[test]
fn energy_is_conserved_without_damping_and_flow() {
    // mu = 0, v = 0, P = 0: released at rest from q = (0.5, 0, 0), 20 tau (about 25 periods
    // of the first mode). Relative energy change below 1e-6 at rtol 1e-9 for the adaptive
    // methods and at h = 1e-3 for RK4 (none of them is symplectic: the drift is the method's
    // error, not physics).
    let params = Params { mu: 0.0, ..Params::PAPER };
    let loads = Loads::steady(0.0, 0.0, 0.0);
    for m in [
        Method::Rk4 { step: 1e-3 },
        Method::Dopri5 { rtol: 1e-9, atol: 1e-11 },
        Method::Dop853 { rtol: 1e-9, atol: 1e-11 },
        Method::Radau5 { rtol: 1e-9, atol: 1e-11 },
    ] {
        let mut s = sim(3, m, params);
        s.set_coordinates(&[0.5, 0.0, 0.0], &[0.0; 3]).unwrap();
        let e0 = s.model().energy(&[0.5, 0.0, 0.0], &[0.0; 3], &loads).unwrap();
        for _ in 0..40 {
            s.advance(0.5).unwrap();
        }
        let (q, p) = (s.q().to_vec(), s.p().to_vec());
        let e1 = s.model().energy(&q, &p, &loads).unwrap();
        assert!(((e1 - e0) / e0).abs() < 1e-6, "{m:?}: energy {e0} -> {e1}");
    }
}

#[test]
fn tight_radau_at_a_static_equilibrium_stays_cheap() {
    // Scene (a) (v = 5 below v_cr) for 50 tau at rtol 1e-12, atol 1e-14: once at rest, the
    // Newton increments are round-off; the step must not collapse (without Radau's tolerance
    // transformation each 0.5-tau call would take about 3.6x the steps of the previous one).
    let mut s = sim(3, Method::Radau5 { rtol: 1e-12, atol: 1e-14 }, Params::PAPER);
    s.set_loads(5.0, 10.0, ALPHA, false).unwrap();
    let mut late = 0;
    for k in 0..100 {
        let st = s.advance(0.5).unwrap();
        if k >= 60 {
            late += st.rhs_calls;
        }
    }
    assert!(late < 20_000, "{late} RHS calls over the last 20 tau at rest");
    let v = s.p().iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(v < 1e-8, "at rest: max |p| = {v:.2e}");
}
