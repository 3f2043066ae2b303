//! Data of the branch figures (docs/physics.md, "Branches of equilibria"), as CSV files for
//! examples/plot_branches.py (both run by `cargo xtask figures`):
//!
//! - `bifurcation.csv`: the equilibria's eta1 versus v at S = 1, alpha = pi, P = 8, 10, 12.5,
//!   15 (the straight pipe and the buckled branch traced through folds and branch points, its
//!   mirror image by symmetry), with stability; `bifurcation_points.csv` the folds, branch
//!   points and Hopf points; `bifurcation_path.csv` the branch rule's path and its v_cr.
//! - `bistability.csv`: the number of stable equilibria at v = 0 over (alpha, P) for S = 1..4.
//!
//! `cargo run --release --example branch_diagrams -- [OUT_DIR (default out/branches)]`

use std::f64::consts::PI;
use std::fmt::Write as _;

use magpipe::model::branches::{Parameter, PathOptions};
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::DynamicSettle;

const V_MAX: f64 = 6.0;

fn main() {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out/branches".into()));
    std::fs::create_dir_all(&out).expect("create the output folder");
    let opts = PathOptions::default();
    let mut settle = DynamicSettle::default();
    // The branch point of the straight pipe at rest (S = 1, alpha = pi) against N, beside the
    // one-mode Rayleigh quotient (an upper bound).
    let gamma = Params::PAPER.gamma;
    println!("branch point at rest, S = 1, alpha = pi: Rayleigh bound {:.4}", PI * PI / 4.0 + gamma * (0.5 - 2.0 / (PI * PI)));
    for n in [1, 2, 3, 4, 6, 8, 10, 12] {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
        let mut events = Vec::new();
        m.field_at_rest(12.0, PI, &opts, &mut settle, &mut events).unwrap();
        println!(
            "  N = {n:2}: P = {:.6}",
            match events.first() {
                Some(magpipe::model::branches::PathEvent::BranchPoint { at, .. }) => *at,
                _ => f64::NAN,
            }
        );
    }
    let mut m = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Exact).unwrap();

    let mut curves = String::from("P,branch,mirror,v,eta1,stable\n");
    let mut points = String::from("P,kind,v,eta1\n");
    let mut path_csv = String::from("P,v,eta1,v_cr,instability\n");
    for p in [8.0, 10.0, 12.5, 15.0] {
        let base = Loads::steady(0.0, p, PI);
        let straight = m.trace_branch(Parameter::FlowVelocity, &base, &[0.0; 3], 1.0, (-0.01, V_MAX), 0.05, 2000).unwrap();
        let mut events = Vec::new();
        let (q_rest, _) = m.field_at_rest(p, PI, &opts, &mut settle, &mut events).unwrap();
        let buckled = m.trace_branch(Parameter::FlowVelocity, &base, &q_rest, 1.0, (-0.01, V_MAX), 0.05, 2000).unwrap();
        for (name, trace) in [("straight", &straight), ("buckled", &buckled)] {
            for mirror in [1.0, -1.0] {
                if name == "straight" && mirror < 0.0 {
                    continue;
                }
                for (v, q, stable) in &trace.points {
                    let eta = m.tip_displacement(q).unwrap().eta1 * mirror;
                    writeln!(curves, "{p},{name},{mirror},{v},{eta},{}", *stable as u8).unwrap();
                }
                for (kind, list) in [("fold", &trace.folds), ("branch point", &trace.branch_points), ("Hopf", &trace.hopf_points)] {
                    for (v, q) in list {
                        let eta = m.tip_displacement(q).unwrap().eta1 * mirror;
                        writeln!(points, "{p},{kind},{v},{eta}").unwrap();
                    }
                }
            }
        }
        let path = m.flow_path(p, PI, 30.0, &opts, &mut settle).unwrap();
        let v_cr = path.critical.v_cr.unwrap_or(30.0);
        for k in 0..=240 {
            let v = V_MAX * k as f64 / 240.0;
            let eq = m.equilibrium_on_path(&path, v, &opts, &mut settle).unwrap();
            if !eq.stable {
                break;
            }
            let eta = m.tip_displacement(&eq.q).unwrap().eta1;
            writeln!(path_csv, "{p},{v},{eta},{v_cr},{}", path.critical.kind.code()).unwrap();
        }
        println!("P = {p}: v_cr = {v_cr:.4} ({:?}), events {:?}", path.critical.kind, path.critical.events);
    }
    std::fs::write(out.join("bifurcation.csv"), curves).unwrap();
    std::fs::write(out.join("bifurcation_points.csv"), points).unwrap();
    std::fs::write(out.join("bifurcation_path.csv"), path_csv).unwrap();

    let mut map = String::from("S,alpha,P,equilibria,stable\n");
    let t0 = std::time::Instant::now();
    let (na, np) = (73, 31);
    for s in 1..=4u32 {
        let mut m = Model::new(Params { segments: s, ..Params::PAPER }, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
        for i in 0..na {
            let alpha = 2.0 * PI * i as f64 / (na - 1) as f64;
            let mut known: Vec<Vec<f64>> = Vec::new();
            for j in 0..np {
                let p = 15.0 * j as f64 / (np - 1) as f64;
                let found = m.equilibria(&Loads::steady(0.0, p, alpha), &known).unwrap();
                let stable = found.iter().filter(|(_, st)| *st).count();
                writeln!(map, "{s},{alpha},{p},{},{stable}", found.len()).unwrap();
                known = found.into_iter().map(|(q, _)| q).collect();
            }
        }
    }
    std::fs::write(out.join("bistability.csv"), map).unwrap();
    println!("bistability map: {} points in {:.1} s; wrote {}", 4 * na * np, t0.elapsed().as_secs_f64(), out.display());
}
