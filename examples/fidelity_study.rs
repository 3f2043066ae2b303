//! Model-fidelity studies behind the defaults and docs (writes CSV into target/study/):
//! quadrature (relative error of the acceleration versus panels x nodes, and its cost) and
//! exact versus cubic-Taylor (tip amplitude of eta1 versus v at P = 0, mu = 0: paper Fig. 9).
//! Run: `cargo run --release --example fidelity_study`; plot with examples/plot_fidelity.py.

use std::fmt::Write as _;
use std::time::Instant;

use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::{SimConfig, Simulation};
use magpipe::solver::Method;

fn severe_state(n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (1..=n).map(|r| 2.5 * if r % 2 == 1 { 1.0 } else { -1.0 } / (r * r) as f64).collect();
    let p = (1..=n).map(|r| 20.0 / (r * r) as f64).collect();
    (q, p)
}

fn quadrature_study(out: &mut String) {
    let loads = Loads { v: 10.0, v_rate: 1.0, p: 10.0, alpha: 1.0, ..Loads::default() };
    writeln!(out, "modes,panels,nodes_per_panel,total_nodes,rel_error,ns_per_rhs,is_default").unwrap();
    for n in [3usize, 6, 12] {
        let (q, p) = severe_state(n);
        let mut reference =
            Model::new(Params::PAPER, Discretisation { modes: n, nodes_per_panel: 40, panels_per_segment: 8 }, Fidelity::Exact).unwrap();
        let mut a = vec![0.0; n];
        reference.acceleration(&q, &p, &loads, &mut a).unwrap();
        let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let default = Discretisation::for_modes(n).resolved(1);
        let mut grid: Vec<(usize, usize)> =
            [1usize, 2, 3, 4, 6].iter().flat_map(|&p| [6usize, 8, 10, 12, 14, 16, 18, 20, 24].map(|k| (p, k))).collect();
        if !grid.contains(&(default.panels_per_segment, default.nodes_per_panel)) {
            grid.push((default.panels_per_segment, default.nodes_per_panel));
        }
        for (panels, nodes) in grid {
            {
                let disc = Discretisation { modes: n, nodes_per_panel: nodes, panels_per_segment: panels };
                let mut m = Model::new(Params::PAPER, disc, Fidelity::Exact).unwrap();
                let mut b = vec![0.0; n];
                if m.acceleration(&q, &p, &loads, &mut b).is_err() {
                    continue;
                }
                let err = a.iter().zip(&b).fold(0.0f64, |e, (x, y)| e.max((x - y).abs())) / scale;
                // Minimum over 7 rounds: robust to other jobs on the machine.
                let reps = 4000;
                let ns = (0..7)
                    .map(|_| {
                        let t = Instant::now();
                        for _ in 0..reps {
                            m.acceleration(std::hint::black_box(&q), &p, &loads, &mut b).unwrap();
                        }
                        t.elapsed().as_nanos() as f64 / reps as f64
                    })
                    .fold(f64::INFINITY, f64::min);
                let is_default = disc == default;
                writeln!(out, "{n},{panels},{nodes},{},{err:.3e},{ns:.0},{}", panels * nodes, is_default as u8).unwrap();
            }
        }
    }
}

/// Range of eta1 over tau in [200, 300] from a small perturbation, at P = 0, mu = 0.
fn amplitude(fidelity: Fidelity, v: f64) -> Result<(f64, f64), String> {
    let cfg = SimConfig {
        params: Params { mu: 0.0, ..Params::PAPER },
        fidelity,
        method: Method::Dopri5 { rtol: 1e-8, atol: 1e-10 },
        ..Default::default()
    };
    let mut sim = Simulation::new(cfg).map_err(|e| e.to_string())?;
    sim.set_loads(v, 0.0, 0.0, false).map_err(|e| e.to_string())?;
    sim.set_coordinates(&[0.05, 0.0, 0.0], &[0.0; 3]).map_err(|e| e.to_string())?;
    sim.advance(200.0).map_err(|e| e.to_string())?;
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for _ in 0..5000 {
        sim.advance(0.02).map_err(|e| e.to_string())?;
        let e = sim.tip().map_err(|e| e.to_string())?.eta1;
        lo = lo.min(e);
        hi = hi.max(e);
    }
    Ok((lo, hi))
}

fn taylor_study(out: &mut String) {
    writeln!(out, "v,exact_min,exact_max,cubic_min,cubic_max,cubic_status").unwrap();
    for k in 0..=14 {
        let v = 6.25 + 0.5 * k as f64;
        let (elo, ehi) = amplitude(Fidelity::Exact, v).unwrap_or((f64::NAN, f64::NAN));
        let (clo, chi, status) = match amplitude(Fidelity::Cubic, v) {
            Ok((a, b)) => (a, b, "ok".to_string()),
            Err(e) => (f64::NAN, f64::NAN, e.replace(',', ";")),
        };
        eprintln!("v = {v:5.2}: exact eta1 in [{elo:.4}, {ehi:.4}]   cubic [{clo:.4}, {chi:.4}] {status}");
        writeln!(out, "{v},{elo},{ehi},{clo},{chi},{status}").unwrap();
    }
}

fn main() {
    std::fs::create_dir_all("target/study").unwrap();
    let mut q = String::new();
    quadrature_study(&mut q);
    std::fs::write("target/study/quadrature.csv", &q).unwrap();
    eprintln!("wrote target/study/quadrature.csv");
    let mut t = String::new();
    taylor_study(&mut t);
    std::fs::write("target/study/taylor.csv", &t).unwrap();
    eprintln!("wrote target/study/taylor.csv");
}
