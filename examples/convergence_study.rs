//! Convergence of the Galerkin discretisation in N: the critical velocity (along the branch
//! rule) and the static tip displacement eta1 at a dozen load cases, N = 1..16 and 24 (the
//! reference), each with the default quadrature for its N. Prints CSV: case, S, P, alpha, v, N,
//! v_cr, eta1. The fit of the error model in src/accuracy.rs comes from this table.
//! Run: `cargo run --release --example convergence_study > target/convergence.csv`.

use magpipe::accuracy::MEASURED_CASES as CASES;
use magpipe::model::{Discretisation, Params};
use magpipe::simulation::{SimConfig, Simulation};

fn main() {
    println!("case,S,P,alpha,v,N,v_cr,eta1");
    for (k, &(s, p, alpha, v)) in CASES.iter().enumerate() {
        for n in (1..=16).chain([24]) {
            let config =
                SimConfig { params: Params { segments: s, ..Params::PAPER }, disc: Discretisation::for_modes(n), ..SimConfig::default() };
            let mut sim = Simulation::new(config).unwrap();
            sim.set_loads(v, p, alpha, false).unwrap();
            let vcr = sim.analysis().map(|a| a.critical_velocity).unwrap_or(f64::NAN);
            let q = sim.equilibrium().unwrap();
            let eta1 = sim.model().tip_displacement(&q).map(|t| t.eta1).unwrap_or(f64::NAN);
            println!("{k},{s},{p},{alpha},{v},{n},{vcr:.12},{eta1:.12}");
        }
        eprintln!("case {k} done");
    }
}
