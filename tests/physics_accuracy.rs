//! The discretisation error estimates and the choice of N against converged solutions (N = 24)
//! at the twelve load cases of `magpipe::accuracy::MEASURED_CASES` (S = 1..4, P = 0..15, alpha
//! over [0, pi], v from 1 to 6.5, some near v_cr).

use magpipe::accuracy::{converged_at, error_estimate, modes_for_accuracy, Converged, MEASURED_CASES};
use magpipe::model::{Discretisation, Loads, Params};
use magpipe::simulation::SimConfig;

fn case(k: usize) -> (SimConfig, Loads) {
    let (s, p, alpha, v) = MEASURED_CASES[k];
    let config = SimConfig { params: Params { segments: s, ..Params::PAPER }, disc: Discretisation::for_modes(3), ..SimConfig::default() };
    (config, Loads::steady(v, p, alpha))
}

fn converged(k: usize) -> Converged {
    let (config, loads) = case(k);
    converged_at(&config, 24, &loads).unwrap()
}

#[test]
fn estimates_bracket_the_true_error_within_a_factor_3_and_the_target_picks_n() {
    let mut worst = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for k in 0..MEASURED_CASES.len() {
        let (config, loads) = case(k);
        let reference = converged(k);
        // The estimate at the default N = 3 (N = 24 has its own error, ~1e-5 relative: the
        // true errors at N = 3 are 2e-3 to 3e-2, so it does not blur the comparison).
        let (x, e) = error_estimate(&config, &loads).unwrap();
        let true_v = (x.critical_velocity - reference.critical_velocity).abs();
        let true_tip = (x.tip.0 - reference.tip.0).hypot(x.tip.1 - reference.tip.1);
        let (rv, rt) = (e.critical_velocity / true_v, e.tip / true_tip);
        assert!((1.0 / 3.0..=3.0).contains(&rv), "case {k}: estimated {:.3e}, true {true_v:.3e} (v_cr)", e.critical_velocity);
        if true_tip > 1e-9 {
            assert!((1.0 / 3.0..=3.0).contains(&rt), "case {k}: estimated {:.3e}, true {true_tip:.3e} (tip)", e.tip);
            worst = (worst.0.min(rv), worst.1.max(rv), worst.2.min(rt), worst.3.max(rt));
        } else {
            // The straight pipe without field: the tip is exact at every N, and so is its estimate.
            assert!(e.tip < 1e-12, "case {k}: {}", e.tip);
        }
        // target_accuracy = 1e-3 gives v_cr within 1e-3 of the converged value, and the tip
        // within 1e-3 L.
        let choice = modes_for_accuracy(&config, &loads, 1e-3).unwrap();
        assert!(choice.met, "case {k}: {choice:?}");
        let n = choice.modes;
        let at = converged_at(&config, n, &loads).unwrap();
        let rel = (at.critical_velocity - reference.critical_velocity).abs() / reference.critical_velocity;
        let tip = (at.tip.0 - reference.tip.0).hypot(at.tip.1 - reference.tip.1);
        assert!(rel <= 1e-3 && tip <= 1e-3, "case {k}: N = {n} gives v_cr off by {rel:.2e}, tip by {tip:.2e}");
        assert!(n > 3 || rel < 1e-3, "case {k}");
        eprintln!("case {k}: v_cr ratio {rv:.2}, tip ratio {rt:.2}, target 1e-3 -> N = {n} (v_cr {rel:.1e}, tip {tip:.1e})");
    }
    eprintln!("estimate / true error: v_cr [{:.2}, {:.2}], tip [{:.2}, {:.2}]", worst.0, worst.1, worst.2, worst.3);
}
