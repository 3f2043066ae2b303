//! The cost of each analysis output along the two scenes of the every-output benchmark (the
//! demo's flow ramp and a field sweep), read at every communication point through the
//! trackers of src/analysis/, against fresh evaluations: `cargo run --release --example
//! analysis_cost [-- N [SCENE [OUTPUT]]]` (SCENE flow or field, OUTPUT one label: only that).
//! Prints the time per point of each output and the trackers' counts.

use std::time::Instant;

use magpipe::analysis::OutputAnalysis;
use magpipe::model::{Discretisation, Loads};
use magpipe::simulation::{SimConfig, Simulation};

fn scene(name: &str) -> Vec<Loads> {
    match name {
        "flow" => (0..=6000).map(|k| Loads::steady(10.0 * k as f64 / 6000.0, 10.0, std::f64::consts::FRAC_PI_3)).collect(),
        _ => (0..=2000).map(|k| Loads::steady(3.0, 12.0 * k as f64 / 2000.0, 2.0)).collect(),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(3);
    let (only_scene, only_output) = (args.get(2).cloned(), args.get(3).cloned());
    let config = SimConfig { disc: Discretisation::for_modes(n), ..SimConfig::default() };
    for name in ["flow", "field"] {
        if only_scene.as_ref().is_some_and(|s| s != name) {
            continue;
        }
        let points = scene(name);
        type Read = fn(&mut OutputAnalysis, &Loads);
        let outputs: [(&str, Read); 6] = [
            ("critical_velocity", |a, l| {
                a.critical(l).unwrap();
            }),
            ("stability_margin", |a, l| {
                a.equilibrium(l).unwrap();
            }),
            ("stable_equilibria", |a, l| {
                a.stable_equilibria(l).unwrap();
            }),
            ("dvcr", |a, l| {
                a.critical_velocity_sensitivity(l).unwrap();
            }),
            ("critical_velocity_error", |a, l| {
                a.critical_velocity_error(l).unwrap();
            }),
            ("tip_error", |a, l| {
                a.tip_error(l).unwrap();
            }),
        ];
        if only_output.as_deref() == Some("fresh") {
            // critical_velocity from a fresh tracker at each of 50 points (the full search).
            let t = Instant::now();
            for l in points.iter().step_by(points.len() / 50).take(50) {
                OutputAnalysis::new(&config).unwrap().critical(l).unwrap();
            }
            println!("{name} N = {n} fresh critical_velocity: {:.1} us per point", t.elapsed().as_secs_f64() / 50.0 * 1e6);
            continue;
        }
        for (label, read) in outputs {
            if only_output.as_ref().is_some_and(|o| o != label) {
                continue;
            }
            let mut a = OutputAnalysis::new(&config).unwrap();
            let t = Instant::now();
            for l in &points {
                read(&mut a, l);
            }
            let per = t.elapsed().as_secs_f64() / points.len() as f64;
            println!("{name} N = {n} {label}: {:.1} us per point, {:?}", per * 1e6, a.counts());
        }
        if only_output.is_some() {
            continue;
        }
        // One fresh evaluation of v_cr (the flow path) at a point of the scene, for scale.
        let l = points[points.len() / 2];
        let t = Instant::now();
        for _ in 0..10 {
            let mut sim = Simulation::new(config).unwrap();
            sim.set_loads(l.v, l.p, l.alpha, false).unwrap();
            sim.analysis().unwrap();
        }
        println!("{name} N = {n} fresh critical_velocity: {:.1} us", t.elapsed().as_secs_f64() / 10.0 * 1e6);
    }
}
