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
//!
//! `--physical` takes MagPipePhysical.fmu's parameters instead (the pipe's properties, by their
//! names in that FMU; its defaults otherwise), derives the groups with `PhysicalPipe::derive`
//! (paper eq. 20, 35, 36) and exports the same dimensionless model in SI units: inputs
//! (U, Ba, alpha) in (m/s, T, rad), with v = U / U_per_v, so that the U column of B and E are
//! those of v over U_per_v (E per m/s^2 of dU/dt; a step of U by dU is the jump x += E dU);
//! outputs (tip_x, tip_y, theta1) in (m, m, rad), the C rows of zeta1 and eta1 times L and
//! y_s = (L (1 + zeta1_s), L eta1_s, theta1_s). A, the states and the time are as above.

use std::fs;
use std::path::PathBuf;

use magpipe::controller::design::{TipTrackerDesign, Weights};
use magpipe::fmu::variables::{start, PipeParameter, PipeParameters};
use magpipe::model::branches::PathOptions;
use magpipe::model::control::{matrix_rows, StateSpace};
use magpipe::model::params::DerivedScales;
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::DynamicSettle;
use serde_json::{json, Map, Value};

const USAGE: &str = "usage: cargo xtask linearise --v V --Ba BA --alpha ALPHA [--S S] [--N N] [--beta B] [--gamma G] [--mu MU] \
[--P-per-Ba K] [--T0 T0] [--tip-tracker H [--coil-tau TAU]] [--out FILE.json]
       cargo xtask linearise --physical --U U --Ba BA --alpha ALPHA [--S S] [--N N] [--L L] [--outer_diameter D] \
[--inner_diameter D] [--matrix_youngs_modulus E0] [--particle_volume_fraction PSI] [--matrix_density RHO] [--particle_density RHO] \
[--composite_remanence BR] [--kelvin_voigt_coefficient A] [--fluid_density RHO] [--gravity G] [--out FILE.json]
(defaults: the FMU's start values; U in m/s, Ba in T, alpha in rad, the pipe's properties in SI units; without --out the JSON \
goes to stdout; --tip-tracker H adds the tip tracker's gains designed by the library for the sample time H s, \
with a coil lag of TAU s: src/controller/)";

/// Options of one linearisation (FMU names and units).
#[derive(Debug, Clone)]
struct Options {
    /// The flow input: v, or U in m/s with `physical`.
    flow: f64,
    ba: f64,
    alpha: f64,
    segments: u32,
    modes: usize,
    beta: f64,
    gamma: f64,
    mu: f64,
    p_per_ba: f64,
    t0: f64,
    /// MagPipePhysical's pipe (`--physical`).
    physical: Option<PipeParameters>,
    /// The tip tracker's sample time and coil lag (s), to design it too.
    tip_tracker: Option<(f64, f64)>,
    out: Option<PathBuf>,
}

fn parse(args: &[String]) -> Result<Options, String> {
    let physical = args.iter().any(|a| a == "--physical");
    let mut o = Options {
        flow: f64::NAN,
        ba: f64::NAN,
        alpha: f64::NAN,
        segments: start::S as u32,
        modes: start::N as usize,
        beta: start::BETA,
        gamma: start::GAMMA,
        mu: start::MU,
        p_per_ba: start::P_PER_BA,
        t0: start::T0,
        physical: physical.then(PipeParameters::default),
        tip_tracker: None,
        out: None,
    };
    let flow_flag = if physical { "--U" } else { "--v" };
    let mut it = args.iter().filter(|a| *a != "--physical");
    while let Some(flag) = it.next() {
        let value = it.next().ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))?;
        let num = || value.parse::<f64>().map_err(|e| format!("{flag} {value}: {e}"));
        let int = || value.parse::<u32>().map_err(|e| format!("{flag} {value}: {e}"));
        let name = flag.trim_start_matches("--");
        if let (Some(pipe), Some(var)) = (o.physical.as_mut(), PipeParameter::ALL.into_iter().find(|p| p.name() == name)) {
            pipe.set_real(var, num()?);
            continue;
        }
        match flag.as_str() {
            f if f == flow_flag => o.flow = num()?,
            "--Ba" => o.ba = num()?,
            "--alpha" => o.alpha = num()?,
            "--S" => o.segments = int()?,
            "--N" => o.modes = int()? as usize,
            "--beta" if !physical => o.beta = num()?,
            "--gamma" if !physical => o.gamma = num()?,
            "--mu" if !physical => o.mu = num()?,
            "--P-per-Ba" | "--P_per_Ba" if !physical => o.p_per_ba = num()?,
            "--T0" if !physical => o.t0 = num()?,
            "--out" => o.out = Some(PathBuf::from(value)),
            "--tip-tracker" if !physical => o.tip_tracker = Some((num()?, o.tip_tracker.map_or(0.0, |t| t.1))),
            "--coil-tau" if !physical => o.tip_tracker = Some((o.tip_tracker.map_or(f64::NAN, |t| t.0), num()?)),
            "--beta" | "--gamma" | "--mu" | "--P-per-Ba" | "--P_per_Ba" | "--T0" => {
                return Err(format!("{flag}: with --physical the groups follow from the pipe's properties\n{USAGE}"))
            }
            _ => return Err(format!("unknown option {flag}\n{USAGE}")),
        }
    }
    for (name, x) in [(flow_flag, o.flow), ("--Ba", o.ba), ("--alpha", o.alpha)] {
        if !x.is_finite() {
            return Err(format!("{name} is required and must be finite\n{USAGE}"));
        }
    }
    if let Some(pipe) = &o.physical {
        // The groups of the pipe (PhysicalPipe::derive, paper eq. 20, 35, 36), as MagPipePhysical's.
        let d = scales_of(pipe)?;
        (o.beta, o.gamma, o.mu, o.p_per_ba, o.t0) = (d.beta, d.gamma, d.mu, d.p_per_tesla, d.t0);
    }
    if !(o.t0 > 0.0 && o.t0.is_finite()) {
        return Err(format!("--T0 must be positive, got {}", o.t0));
    }
    Ok(o)
}

/// The groups and scales of a pipe; a pipe that conveys no fluid has no U per v.
fn scales_of(pipe: &PipeParameters) -> Result<DerivedScales, String> {
    let d = pipe.pipe().derive().map_err(|e| format!("the pipe's properties: {e}"))?;
    if !(d.u_per_v.is_finite() && d.u_per_v > 0.0) {
        return Err(format!("this pipe gives U per v = {}: it must convey fluid (inner_diameter, fluid_density > 0)", d.u_per_v));
    }
    Ok(d)
}

/// The core's dimensionless model about the branch rule's equilibrium of steady (v, P, alpha),
/// its eigenvalues per tau and the static residual there.
struct Dimensionless {
    ss: StateSpace,
    eigenvalues: Vec<(f64, f64)>,
    residual: f64,
    loads: Loads,
}

fn dimensionless(o: &Options, v: f64) -> Result<Dimensionless, String> {
    let params = Params { beta: o.beta, gamma: o.gamma, mu: o.mu, segments: o.segments, ..Params::PAPER };
    let mut model = Model::new(params, Discretisation::for_modes(o.modes), Fidelity::Exact).map_err(|e| e.to_string())?;
    let p = o.p_per_ba * o.ba;
    let loads = Loads::steady(v, p, o.alpha);
    // The branch rule's equilibrium (src/model/branches/), as the FMU's initial_state = 1.
    let sol = model
        .path_equilibrium(&loads, &PathOptions::default(), &mut DynamicSettle::default())
        .map_err(|e| format!("no static equilibrium at Ba = {} T, alpha = {} rad and the flow given: {e}", o.ba, o.alpha))?;
    if !sol.stable {
        eprintln!("xtask linearise: no stable equilibrium is left at these inputs; linearising about the unstable one");
    }
    let ss = model.state_space(&sol.q, &loads).map_err(|e| e.to_string())?;
    let eig = model.linearise(&sol.q, &loads).map_err(|e| e.to_string())?.eigenvalues().map_err(|e| e.to_string())?;
    let residual = model.static_residual(&sol.q, &loads, None).map_err(|e| e.to_string())?.amax();
    Ok(Dimensionless { ss, eigenvalues: eig.iter().map(|z| (z.re, z.im)).collect(), residual, loads })
}

/// The linearisation as JSON text, in MagPipe.fmu's units or (`--physical`) MagPipePhysical.fmu's.
fn linearise_json(o: &Options) -> Result<String, String> {
    let scales = o.physical.as_ref().map(scales_of).transpose()?;
    // v of the core: MagPipe's input, or U / U_per_v.
    let u_per_v = scales.map_or(1.0, |d| d.u_per_v);
    let v = o.flow / u_per_v;
    let core = dimensionless(o, v)?;
    let ss = &core.ss;
    let n = ss.q_s.len();
    let t0 = o.t0;
    // Per unit of the FMU's inputs: v (or U), Ba, alpha; outputs zeta1, eta1, theta1 (or the tip in m).
    let input_scale = [1.0 / u_per_v, o.p_per_ba, 1.0];
    let length = o.physical.map_or(1.0, |p| p.length);
    let output_scale = [length, length, 1.0];
    // A: q rows keep the identity (dq/dt = w); w rows scale A21 by 1/T0^2 and A22 by 1/T0.
    let fmu = ss.in_seconds(t0, input_scale, output_scale);
    let tip_tracker = match o.tip_tracker {
        None => Value::Null,
        Some((h, coil_tau)) => {
            let design = TipTrackerDesign::new(&fmu, [o.ba, o.alpha], h, coil_tau, &Weights::DEFAULT)
                .map_err(|e| format!("the tip tracker: {e}"))?;
            json!({ "h": h, "coil_tau": coil_tau, "K": matrix_rows(&design.k), "L": matrix_rows(&design.l),
                    "closed_loop_radius": design.closed_loop_radius, "estimator_radius": design.estimator_radius })
        }
    };
    let fmu = fmu.to_rows();
    let (a, b, e, c, d) = (fmu.a, fmu.b, fmu.e, fmu.c, fmu.d);
    let states: Vec<String> = (1..=n).map(|i| format!("q{i} - q{i}_s")).chain((1..=n).map(|i| format!("dq{i}/dt"))).collect();
    let state_units: Vec<&str> = (0..2 * n).map(|i| if i < n { "1" } else { "1/s" }).collect();
    let max_real = core.eigenvalues.first().map_or(f64::NAN, |z| z.0);
    let p = core.loads.p;
    let mut parameters = Map::new();
    if let Some(pipe) = &o.physical {
        for var in PipeParameter::ALL {
            parameters.insert(var.name().into(), json!(pipe.real(var)));
        }
    }
    let groups = json!({
        "beta": o.beta, "gamma": o.gamma, "mu": o.mu, "S": o.segments, "N": n,
        "P_per_Ba": o.p_per_ba, "T0": t0, "model": "exact"
    });
    parameters.extend(groups.as_object().expect("an object").clone());
    let (flow, flow_unit, outputs, output_units, about, operating_point, y_s) = match scales {
        None => (
            "v",
            "1",
            ["zeta1", "eta1", "theta1"],
            ["1", "1", "rad"],
            "dx/dt = A x + B (u - u_s) + E dv/dt, y = y_s + C x + D (u - u_s); x = (q - q_s, dq/dt), t in seconds \
             (t = T0 tau); a step dv of v between FMU steps is the jump x += E dv (flow impulse) plus the B column of v. \
             'dimensionless' holds the core's model in tau with inputs (v, P, alpha) and states (q - q_s, dq/dtau).",
            json!({ "v": v, "Ba": o.ba, "alpha": o.alpha, "P": p }),
            ss.y_s.clone(),
        ),
        Some(d) => {
            parameters.insert("U_per_v".into(), json!(d.u_per_v));
            (
                "U",
                "m/s",
                ["tip_x", "tip_y", "theta1"],
                ["m", "m", "rad"],
                "MagPipePhysical.fmu's units: dx/dt = A x + B (u - u_s) + E dU/dt, y = y_s + C x + D (u - u_s); u = (U, Ba, alpha) \
                 in (m/s, T, rad), y = (tip_x, tip_y, theta1) in (m, m, rad), x = (q - q_s, dq/dt), t in seconds (t = T0 tau); \
                 a step dU of U between FMU steps is the jump x += E dU (flow impulse) plus the B column of U. 'dimensionless' \
                 holds the core's model in tau with inputs (v, P, alpha), v = U / U_per_v, P = P_per_Ba Ba, and outputs \
                 (zeta1, eta1, theta1) = (tip_x / L - 1, tip_y / L, theta1).",
                json!({ "U": o.flow, "Ba": o.ba, "alpha": o.alpha, "v": v, "P": p }),
                vec![length * (1.0 + ss.y_s[0]), length * ss.y_s[1], ss.y_s[2]],
            )
        }
    };
    let doc: Value = json!({
        "format": "magpipe-linearisation/1",
        "about": about,
        "generator": format!("cargo xtask linearise (magpipe {})", env!("CARGO_PKG_VERSION")),
        "fmu": if scales.is_some() { "MagPipePhysical" } else { "MagPipe" },
        "time_unit": "s",
        "parameters": parameters,
        "operating_point": operating_point,
        "states": states,
        "state_units": state_units,
        "inputs": [flow, "Ba", "alpha"],
        "input_units": [flow_unit, "T", "rad"],
        "outputs": outputs,
        "output_units": output_units,
        "u_s": [o.flow, o.ba, o.alpha],
        "q_s": ss.q_s,
        "y_s": y_s,
        "static_residual": core.residual,
        "A": a,
        "B": b,
        "E": e,
        "C": c,
        "D": d,
        "eigenvalues_per_s": core.eigenvalues.iter().map(|z| [z.0 / t0, z.1 / t0]).collect::<Vec<_>>(),
        "stability_margin_per_tau": max_real,
        "stable": max_real <= 0.0,
        "dimensionless": ss.to_rows(),
        "tip_tracker": tip_tracker,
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
