//! `cargo xtask linearise`: the linear state-space model of the pipe about the static
//! equilibrium of given inputs, from the core library's `Model::state_space`, converted to the
//! FMU's units and written as JSON (docs/control.md, loader: examples/magpipe_linear.py).
//!
//! The core works in dimensionless time tau with inputs (v, P, alpha) and states
//! (q - q_s, p = dq/dtau). The FMU's time is t = T0 tau (seconds) and its field input is Ba with
//! P = P_per_Ba Ba. The exported model uses
//!
//! - states   x = (q - q_s, dq/dt): the generalised coordinates and their rates in 1/s
//!   (w = p / T0),
//! - inputs   u - u_s = (v - v_s, Ba - Ba_s, alpha - alpha_s) in (1, T, rad),
//! - outputs  y - y_s = (zeta1, eta1, theta1) - y_s in (1, 1, rad),
//! - `dx/dt = A x + B (u - u_s) + E dv/dt`, `y = y_s + C x + D (u - u_s)` with D = 0.
//!
//! From `dq/dtau = p` and `dp/dtau = A21 dq + A22 p + B2 du_core + E2 dv/dtau`:
//! `A = [[0, I], [A21 / T0^2, A22 / T0]]`, `B = [0; B2 diag(1, P_per_Ba, 1) / T0^2]`,
//! `E = [0; E2 / T0]` (per 1/s of dv/dt). A step of v by dv between two FMU steps (the FMU's
//! flow impulse) is the jump `x(0+) = x(0-) + E dv` followed by the B column of v.
//! The eigenvalues of A are those of the core's matrix divided by T0.

use std::fs;
use std::path::PathBuf;

use magpipe::fmu::variables::start;
use magpipe::model::branches::PathOptions;
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::DynamicSettle;
use serde_json::json;

const USAGE: &str = "usage: cargo xtask linearise --v V --Ba BA --alpha ALPHA [--S S] [--N N] [--beta B] [--gamma G] [--mu MU] \
[--P-per-Ba K] [--T0 T0] [--out FILE.json]   (defaults: the FMU's start values; without --out the JSON goes to stdout)";

/// Options of one linearisation (FMU names and units).
#[derive(Debug, Clone)]
struct Options {
    v: f64,
    ba: f64,
    alpha: f64,
    segments: u32,
    modes: usize,
    beta: f64,
    gamma: f64,
    mu: f64,
    p_per_ba: f64,
    t0: f64,
    out: Option<PathBuf>,
}

fn parse(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        v: f64::NAN,
        ba: f64::NAN,
        alpha: f64::NAN,
        segments: start::S as u32,
        modes: start::N as usize,
        beta: start::BETA,
        gamma: start::GAMMA,
        mu: start::MU,
        p_per_ba: start::P_PER_BA,
        t0: start::T0,
        out: None,
    };
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        let value = it.next().ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))?;
        let num = || value.parse::<f64>().map_err(|e| format!("{flag} {value}: {e}"));
        let int = || value.parse::<u32>().map_err(|e| format!("{flag} {value}: {e}"));
        match flag.as_str() {
            "--v" => o.v = num()?,
            "--Ba" => o.ba = num()?,
            "--alpha" => o.alpha = num()?,
            "--S" => o.segments = int()?,
            "--N" => o.modes = int()? as usize,
            "--beta" => o.beta = num()?,
            "--gamma" => o.gamma = num()?,
            "--mu" => o.mu = num()?,
            "--P-per-Ba" | "--P_per_Ba" => o.p_per_ba = num()?,
            "--T0" => o.t0 = num()?,
            "--out" => o.out = Some(PathBuf::from(value)),
            _ => return Err(format!("unknown option {flag}\n{USAGE}")),
        }
    }
    for (name, x) in [("--v", o.v), ("--Ba", o.ba), ("--alpha", o.alpha)] {
        if !x.is_finite() {
            return Err(format!("{name} is required and must be finite\n{USAGE}"));
        }
    }
    if !(o.t0 > 0.0 && o.t0.is_finite()) {
        return Err(format!("--T0 must be positive, got {}", o.t0));
    }
    Ok(o)
}

/// Row-major rows of an r x c matrix given by a closure.
fn rows(r: usize, c: usize, f: impl Fn(usize, usize) -> f64) -> Vec<Vec<f64>> {
    (0..r).map(|i| (0..c).map(|j| f(i, j)).collect()).collect()
}

/// The linearisation as JSON text.
fn linearise_json(o: &Options) -> Result<String, String> {
    let params = Params { beta: o.beta, gamma: o.gamma, mu: o.mu, segments: o.segments, ..Params::PAPER };
    let mut model = Model::new(params, Discretisation::for_modes(o.modes), Fidelity::Exact).map_err(|e| e.to_string())?;
    let p = o.p_per_ba * o.ba;
    let loads = Loads::steady(o.v, p, o.alpha);
    // The branch rule's equilibrium (src/model/branches/), as the FMU's initial_state = 1.
    let sol = model
        .path_equilibrium(&loads, &PathOptions::default(), &mut DynamicSettle::default())
        .map_err(|e| format!("no static equilibrium at v = {}, Ba = {} (P = {p}), alpha = {}: {e}", o.v, o.ba, o.alpha))?;
    if !sol.stable {
        eprintln!("xtask linearise: no stable equilibrium is left at these inputs; linearising about the unstable one");
    }
    let ss = model.state_space(&sol.q, &loads).map_err(|e| e.to_string())?;
    let eig = model.linearise(&sol.q, &loads).map_err(|e| e.to_string())?.eigenvalues().map_err(|e| e.to_string())?;
    let n = model.modes();
    let t0 = o.t0;
    let input_scale = [1.0, o.p_per_ba, 1.0];
    // A: q rows keep the identity (dq/dt = w); w rows scale A21 by 1/T0^2 and A22 by 1/T0.
    let a = rows(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, _) => ss.a[(i, j)],
        (false, true) => ss.a[(i, j)] / (t0 * t0),
        (false, false) => ss.a[(i, j)] / t0,
    });
    let b = rows(2 * n, 3, |i, j| if i < n { 0.0 } else { ss.b[(i, j)] * input_scale[j] / (t0 * t0) });
    let e: Vec<f64> = (0..2 * n).map(|i| if i < n { 0.0 } else { ss.e[i] / t0 }).collect();
    let c = rows(3, 2 * n, |i, j| ss.c[(i, j)]);
    let d = rows(3, 3, |i, j| ss.d[(i, j)]);
    let states: Vec<String> = (1..=n).map(|i| format!("q{i} - q{i}_s")).chain((1..=n).map(|i| format!("dq{i}/dt"))).collect();
    let state_units: Vec<&str> = (0..2 * n).map(|i| if i < n { "1" } else { "1/s" }).collect();
    let max_real = eig.first().map_or(f64::NAN, |z| z.re);
    let doc = json!({
        "format": "magpipe-linearisation/1",
        "about": "dx/dt = A x + B (u - u_s) + E dv/dt, y = y_s + C x + D (u - u_s); x = (q - q_s, dq/dt), t in seconds \
                  (t = T0 tau); a step dv of v between FMU steps is the jump x += E dv (flow impulse) plus the B column of v. \
                  'dimensionless' holds the core's model in tau with inputs (v, P, alpha) and states (q - q_s, dq/dtau).",
        "generator": format!("cargo xtask linearise (magpipe {})", env!("CARGO_PKG_VERSION")),
        "time_unit": "s",
        "parameters": {
            "beta": o.beta, "gamma": o.gamma, "mu": o.mu, "S": o.segments, "N": n,
            "P_per_Ba": o.p_per_ba, "T0": t0, "model": "exact"
        },
        "operating_point": { "v": o.v, "Ba": o.ba, "alpha": o.alpha, "P": p },
        "states": states,
        "state_units": state_units,
        "inputs": ["v", "Ba", "alpha"],
        "input_units": ["1", "T", "rad"],
        "outputs": ["zeta1", "eta1", "theta1"],
        "output_units": ["1", "1", "rad"],
        "u_s": [o.v, o.ba, o.alpha],
        "q_s": ss.q_s,
        "y_s": ss.y_s,
        "static_residual": model.static_residual(&sol.q, &loads, None).map_err(|e| e.to_string())?.amax(),
        "A": a,
        "B": b,
        "E": e,
        "C": c,
        "D": d,
        "eigenvalues_per_s": eig.iter().map(|z| [z.re / t0, z.im / t0]).collect::<Vec<_>>(),
        "stability_margin_per_tau": max_real,
        "stable": max_real <= 0.0,
        "dimensionless": ss.to_rows(),
    });
    serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())
}

/// Entry point of `cargo xtask linearise ARGS`.
pub fn run(args: &[String]) -> Result<(), String> {
    if args.iter().any(|a| a == "-h" || a == "--help") {
        println!("{USAGE}");
        return Ok(());
    }
    let o = parse(args)?;
    let text = linearise_json(&o)?;
    match &o.out {
        Some(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
            }
            fs::write(path, text + "\n").map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            eprintln!("xtask: wrote {}", path.display());
        }
        None => println!("{text}"),
    }
    Ok(())
}
