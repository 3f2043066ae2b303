//! The strong-field grid: every initialisation at rest in the branch rule's equilibrium and
//! every analysis output for |P| up to 100, alpha in 5-degree steps, S = 1..4, the paper's groups
//! and a heavy slender lab pipe, at v below and above v_cr: `cargo run --release --example
//! strong_fields`. Prints each failure and the counts (`stable_equilibria` is not counted beyond
//! |P| = 20, by design: docs/fmu.md).

use magpipe::analysis::{AnalysisError, OutputAnalysis};
use magpipe::model::branches::BranchError;
use magpipe::model::{Loads, Params};
use magpipe::simulation::{SimConfig, Simulation};

fn main() {
    let lab = Params { beta: 0.33, gamma: 110.0, mu: 0.01, segments: 1, ..Params::PAPER };
    let mut failures = 0;
    let mut total = 0;
    let mut uncounted = 0;
    for (name, base) in [("paper", Params::PAPER), ("lab", lab)] {
        for s in 1..=4u32 {
            let config = SimConfig { params: Params { segments: s, ..base }, ..SimConfig::default() };
            for p in [20.0, 40.0, 60.0, 100.0] {
                for deg in (0..360).step_by(5) {
                    let alpha = (deg as f64).to_radians();
                    let mut a = OutputAnalysis::new(&config).unwrap();
                    let vcr = match a.critical(&Loads::steady(0.0, p, alpha)) {
                        Ok(c) => c.critical_velocity,
                        Err(e) => {
                            failures += 1;
                            println!("{name} S = {s} P = {p} alpha = {deg} deg: critical velocity: {e}");
                            continue;
                        }
                    };
                    for v in [0.5 * vcr, 1.2 * vcr + 0.5] {
                        total += 1;
                        let l = Loads::steady(v, p, alpha);
                        let mut sim = Simulation::new(config).unwrap();
                        sim.set_loads(v, p, alpha, false).unwrap();
                        let mut why = Vec::new();
                        if let Err(e) = sim.start_at_equilibrium() {
                            why.push(format!("start: {e}"));
                        }
                        if let Err(e) = a.equilibrium(&l) {
                            why.push(format!("margin: {e}"));
                        }
                        // Beyond SEARCH_VERIFIED_P the count is not given, by design.
                        match a.stable_equilibria(&l) {
                            Err(AnalysisError::Branch(BranchError::SearchUnverified { .. })) => uncounted += 1,
                            Err(e) => why.push(format!("census: {e}")),
                            Ok(_) => {}
                        }
                        if let Err(e) = a.critical_velocity_error(&l) {
                            why.push(format!("v_cr error: {e}"));
                        }
                        if let Err(e) = a.tip_error(&l) {
                            why.push(format!("tip error: {e}"));
                        }
                        if !why.is_empty() {
                            failures += 1;
                            println!("{name} S = {s} P = {p} alpha = {deg} deg v = {v:.3} (v_cr {vcr:.3}): {}", why.join("; "));
                        }
                    }
                }
            }
        }
    }
    println!("{failures} failures in {total} points; stable_equilibria not counted (|P| > 20) at {uncounted}");
}
