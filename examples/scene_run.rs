//! Runs the limit-cycle scene of the work-precision benchmark (v = 10, P = 10, alpha = pi/3,
//! S = 1, 100 tau sampled every 0.5 tau) once with one method and prints its cost, for
//! profilers and quick experiments:
//! `cargo run --release --example scene_run -- N [auto|radau5|dop853|dopri5] [rtol] [atol] [nodes] [panels]`
//! (defaults: the library default method and quadrature). With MAGPIPE_REF=file, the eta1
//! samples are compared with (or, if absent, written to) that file.
use magpipe::model::Discretisation;
use magpipe::simulation::{SimConfig, Simulation, DEFAULT_METHOD};
use magpipe::solver::Method;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize| args.get(i).and_then(|s| s.parse::<f64>().ok());
    let modes = num(0).unwrap_or(3.0) as usize;
    let rtol = num(2).unwrap_or(1e-3);
    let atol = num(3).unwrap_or(rtol / 100.0);
    let method = match args.get(1).map(String::as_str) {
        Some("auto") => Method::Auto { rtol, atol },
        Some("radau5") => Method::Radau5 { rtol, atol },
        Some("dop853") => Method::Dop853 { rtol, atol },
        Some("dopri5") => Method::Dopri5 { rtol, atol },
        _ => DEFAULT_METHOD,
    };
    let mut disc = Discretisation::for_modes(modes);
    if let (Some(nodes), Some(panels)) = (num(4), num(5)) {
        disc.nodes_per_panel = nodes as usize;
        disc.panels_per_segment = panels as usize;
    }
    let cfg = SimConfig { disc, method, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(10.0, 10.0, std::f64::consts::FRAC_PI_3, false).unwrap();
    let t = std::time::Instant::now();
    let (mut rhs, mut jac, mut steps, mut eta) = (0, 0, 0, Vec::new());
    for _ in 0..200 {
        let s = sim.advance(0.5).unwrap();
        rhs += s.rhs_calls;
        jac += s.jacobians;
        steps += s.accepted;
        eta.push(sim.tip().unwrap().eta1);
    }
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let (lo, hi) = eta.iter().fold((f64::MAX, f64::MIN), |(l, h), &e| (l.min(e), h.max(e)));
    print!("N = {modes} {method:?} {disc:?}: {ms:.1} ms, {rhs} rhs, {jac} jac, {steps} steps, eta1 in [{lo:.6}, {hi:.6}]");
    if let Ok(path) = std::env::var("MAGPIPE_REF") {
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let r: Vec<f64> = text.lines().map(|l| l.parse().unwrap()).collect();
                let (rl, rh) = r.iter().fold((f64::MAX, f64::MIN), |(l, h), &e| (l.min(e), h.max(e)));
                let err = eta.iter().zip(&r).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / (rh - rl);
                let range_err = ((hi - lo) - (rh - rl)).abs() / (rh - rl);
                print!(", error {err:.2e}, range error {range_err:.2e}");
            }
            Err(_) => std::fs::write(&path, eta.iter().map(|e| format!("{e:e}\n")).collect::<String>()).unwrap(),
        }
    }
    println!();
}
