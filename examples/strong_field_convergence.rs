//! The discretisation error at strong fields: v_cr and the static tip of the branch rule at
//! half v_cr with the default N = 3 against N = 24, and the FMU's estimate (from N = 8) against
//! that true error, for S = 1..4, P = 40, 60, 100 (or the P given) and six field angles:
//! `cargo run --release --example strong_field_convergence [P ...]`. Prints one line a point.

use magpipe::accuracy::{converged_at, error_estimate};
use magpipe::model::{Loads, Params};
use magpipe::simulation::{SimConfig, Simulation};

fn main() {
    // Optional: the loads P to use instead of 40, 60, 100.
    let loads: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("P")).collect();
    let loads = if loads.is_empty() { vec![40.0, 60.0, 100.0] } else { loads };
    println!("S P alpha_deg v v_cr3 v_cr24 err_vcr est_vcr ratio_vcr tip_err est_tip ratio_tip");
    for s in 1..=4u32 {
        let config = SimConfig { params: Params { segments: s, ..Params::PAPER }, ..SimConfig::default() };
        for &p in &loads {
            for deg in [20.0f64, 60.0, 100.0, 150.0, 205.0, 300.0] {
                let alpha = deg.to_radians();
                let mut sim = Simulation::new(config).unwrap();
                sim.set_loads(0.0, p, alpha, false).unwrap();
                let vcr = match sim.analysis() {
                    Ok(a) => a.critical_velocity,
                    Err(e) => {
                        println!("{s} {p} {deg} v_cr failed: {e}");
                        continue;
                    }
                };
                let l = Loads::steady(0.5 * vcr.min(30.0), p, alpha);
                let (x, e) = match error_estimate(&config, &l) {
                    Ok(r) => r,
                    Err(err) => {
                        println!("{s} {p} {deg} estimate failed: {err}");
                        continue;
                    }
                };
                let r = match converged_at(&config, 24, &l) {
                    Ok(r) => r,
                    Err(err) => {
                        println!("{s} {p} {deg} N = 24 failed: {err}");
                        continue;
                    }
                };
                let tv = (x.critical_velocity - r.critical_velocity).abs();
                let tt = (x.tip.0 - r.tip.0).hypot(x.tip.1 - r.tip.1);
                println!(
                    "{s} {p} {deg} {:.3} {:.5} {:.5} {tv:.2e} {:.2e} {:.2} {tt:.2e} {:.2e} {:.2}",
                    l.v,
                    x.critical_velocity,
                    r.critical_velocity,
                    e.critical_velocity,
                    e.critical_velocity / tv,
                    e.tip,
                    e.tip / tt
                );
            }
        }
    }
}
