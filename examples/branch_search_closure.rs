//! Whether the branch search (`Model::equilibria`) is closed under continuation: over a full turn
//! of alpha in `n` steps at (S, P, v), the equilibria that Newton's method continues from the roots
//! found at either neighbouring angle but that the search at the angle itself does not find.
//! The figures of docs/fmu.md ("No count beyond |P| = 20") and docs/model.md (section 8).
//!
//! `cargo run --release --example branch_search_closure -- S P v n` (e.g. `4 60 2 180`); prints
//! each angle with misses and a summary line.

use magpipe::model::statics::NewtonOptions;
use magpipe::model::{Loads, Params};
use magpipe::simulation::{SimConfig, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: f64| args.get(k).and_then(|a| a.parse().ok()).unwrap_or(default);
    let (s, p, v, n) = (arg(0, 4.0) as u32, arg(1, 60.0), arg(2, 2.0), arg(3, 180.0) as usize);
    let config = SimConfig { params: Params { segments: s, ..Params::PAPER }, ..SimConfig::default() };
    let alphas: Vec<f64> = (0..n).map(|k| 2.0 * std::f64::consts::PI * k as f64 / n as f64).collect();
    let mut sim = Simulation::new(config).expect("the paper's groups");
    let mut sets = Vec::with_capacity(n);
    for &alpha in &alphas {
        sim.set_loads(v, p, alpha, false).expect("loads within the model's bounds");
        let known = sim.equilibrium().map(|q| vec![q]).unwrap_or_default();
        let found = sim.model().equilibria(&Loads::steady(v, p, alpha), &known).unwrap_or_default();
        sets.push(found);
    }
    let m = sim.model();
    let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    let (mut misses, mut stable_misses) = (0, 0);
    for i in 0..n {
        let l = Loads::steady(v, p, alphas[i]);
        let mut extra: Vec<(Vec<f64>, bool)> = Vec::new();
        for j in [(i + n - 1) % n, (i + 1) % n] {
            for (r, _) in &sets[j] {
                let Ok(sol) = m.newton_static(&l, r, NewtonOptions::default()) else { continue };
                if !sets[i].iter().chain(&extra).any(|(f, _)| same(f, &sol.q)) {
                    let stable = m.is_stable(&sol.q, &l).unwrap_or(false);
                    extra.push((sol.q, stable));
                }
            }
        }
        if !extra.is_empty() {
            misses += extra.len();
            stable_misses += extra.iter().filter(|e| e.1).count();
            let shown: Vec<String> = extra.iter().map(|(q, s)| format!("{}{:+.3?}", if *s { "stable " } else { "" }, q)).collect();
            println!("alpha {:.4}: found {}, missed {}", alphas[i], sets[i].len(), shown.join(", "));
        }
    }
    println!("S = {s}, P = {p}, v = {v}: {misses} equilibria missed ({stable_misses} stable) over {n} angles");
}
