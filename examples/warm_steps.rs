//! The cost of small communication steps: 20 tau of the limit cycle (v = 10, P = 10,
//! alpha = pi/3, from the straight pipe at rest, default quadrature) advanced in steps of
//! dtau = 0.5, 0.05, 0.005 and 0.001 with one method, for N = 3, 6 and 10. Prints right-hand
//! sides, Jacobians, LU factorisations and wall time of each run, and each as a ratio to the
//! dtau = 0.5 run of the same N (measured in this process), as a Markdown table:
//! `cargo run --release --example warm_steps -- [auto|rk4=STEP|dopri5|dop853|radau5] [N ...]`
//! (defaults: the library default method, N = 3 6 10; the adaptive methods at rtol 1e-3,
//! atol 1e-5, the default). Time is the CPU time of the thread (robust against other jobs on
//! a shared machine), the best of up to 3 runs. `WARM_STEPS_DTAU=0.001` runs that step only,
//! once (for instruction counts under `valgrind --tool=callgrind`).

use magpipe::model::Discretisation;
use magpipe::simulation::{SimConfig, Simulation, DEFAULT_METHOD};
use magpipe::solver::{Method, Stats};

const STEPS: [f64; 4] = [0.5, 0.05, 0.005, 0.001];
const SPAN: f64 = 20.0;

/// CPU time of this thread (s).
fn cpu_now() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid timespec to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Work and CPU time (s) of the run with communication step `dtau`, and eta1 at the end.
fn run(modes: usize, method: Method, dtau: f64) -> (Stats, f64, f64) {
    let cfg = SimConfig { disc: Discretisation::for_modes(modes), method, ..SimConfig::default() };
    let mut best = f64::INFINITY;
    let mut out = (Stats::default(), 0.0);
    let repeats = if std::env::var_os("WARM_STEPS_DTAU").is_some() { 1 } else { 3 };
    for _ in 0..repeats {
        let mut sim = Simulation::new(cfg).unwrap();
        sim.set_loads(10.0, 10.0, std::f64::consts::FRAC_PI_3, false).unwrap();
        let steps = (SPAN / dtau).round() as usize;
        let mut total = Stats::default();
        let start = cpu_now();
        for _ in 0..steps {
            total += &sim.advance(dtau).unwrap();
        }
        let wall = cpu_now() - start;
        best = best.min(wall);
        out = (total, sim.tip().unwrap().eta1);
        if wall > 2.0 {
            break;
        }
    }
    (out.0, best, out.1)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (rtol, atol) = (1e-3, 1e-5);
    let method = match args.first().map(String::as_str) {
        Some(s) if s.starts_with("rk4") => Method::Rk4 { step: s.strip_prefix("rk4=").and_then(|v| v.parse().ok()).unwrap_or(0.01) },
        Some("dopri5") => Method::Dopri5 { rtol, atol },
        Some("dop853") => Method::Dop853 { rtol, atol },
        Some("radau5") => Method::Radau5 { rtol, atol },
        _ => DEFAULT_METHOD,
    };
    let mut modes: Vec<usize> = args.iter().skip(1).filter_map(|s| s.parse().ok()).collect();
    if modes.is_empty() {
        modes = vec![3, 6, 10];
    }
    println!("{method:?}, {SPAN} tau of the limit cycle (v = 10, P = 10, alpha = pi/3)\n");
    println!("| N | dtau | rhs | Jacobians | LUs | CPU time (ms) | rhs ratio | Jacobian ratio | LU ratio | time ratio | eta1(20) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let only: Option<f64> = std::env::var("WARM_STEPS_DTAU").ok().and_then(|s| s.parse().ok());
    let steps: Vec<f64> = only.map_or(STEPS.to_vec(), |d| vec![d]);
    for &n in &modes {
        let mut base: Option<(Stats, f64)> = None;
        for &dtau in &steps {
            let (s, wall, eta) = run(n, method, dtau);
            let (b, bw) = *base.get_or_insert((s, wall));
            let ratio = |a: u64, b: u64| if b == 0 { "-".to_string() } else { format!("{:.2}", a as f64 / b as f64) };
            println!(
                "| {n} | {dtau} | {} | {} | {} | {:.1} | {} | {} | {} | {:.2} | {eta:.6} |",
                s.rhs_calls,
                s.jacobians,
                s.factorizations,
                wall * 1e3,
                ratio(s.rhs_calls, b.rhs_calls),
                ratio(s.jacobians, b.jacobians),
                ratio(s.factorizations, b.factorizations),
                wall / bw,
            );
        }
    }
}
