//! The cost of the design sensitivities (src/model/sensitivity.rs, docs/sensitivity.md) against
//! one critical-velocity evaluation along the branch rule's path (`Model::flow_path`, the FMU's
//! critical_velocity), measured in one run as ratios of thread CPU time (best of 5):
//! `cargo run --release --example sensitivity_cost`.
//!
//! For each case: the path (1 unit); dv_cr/d(P, alpha) as the FMU computes them (the Hopf point
//! refined, two derivatives); dv_cr in every magnetisation number; its marginal cost per
//! parameter; the central differences it replaces (2 paths per parameter); the stability
//! margin's and the static equilibrium's derivatives in every parameter.
//!
//! `sensitivity_cost path|fmu|all S P ALPHA` runs one computation once, for instruction counts:
//! `valgrind --tool=callgrind target/release/examples/sensitivity_cost fmu 1 10 1.0472`
//! (`path`: the path only; `fmu`: the path plus dvcr_dBa, dvcr_dalpha; `all`: the path plus
//! dv_cr in P, alpha and every magnetisation number).

use magpipe::model::branches::{FlowPath, PathOptions};
use magpipe::model::sensitivity::DesignParameter as D;
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params, Pattern, Segment};
use magpipe::simulation::DynamicSettle;

/// CPU time of this thread (s).
fn cpu_now() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid timespec to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Best CPU time of 5 runs of `f`.
fn best<T>(mut f: impl FnMut() -> T) -> f64 {
    (0..5)
        .map(|_| {
            let t = cpu_now();
            std::hint::black_box(f());
            cpu_now() - t
        })
        .fold(f64::INFINITY, f64::min)
}

fn model(params: Params) -> Model {
    Model::new(params, Discretisation::for_modes(3), Fidelity::Exact).unwrap()
}

fn path(m: &mut Model, p: f64, alpha: f64) -> FlowPath {
    m.flow_path(p, alpha, 30.0, &PathOptions::default(), &mut DynamicSettle::default()).unwrap()
}

fn four_segments() -> Params {
    let s = |end, strength, angle| Segment { end, strength, angle };
    Params::PAPER.with_pattern(Pattern::new(&[s(0.23, 1.0, 0.0), s(0.51, -0.7, 0.3), s(0.74, 1.3, -0.5), s(1.0, -0.4, 1.1)]).unwrap())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(mode) = args.first() {
        let usage = "usage: sensitivity_cost [path|fmu|all S P ALPHA]";
        let num = |i: usize| -> f64 { args.get(i).and_then(|a| a.parse().ok()).expect(usage) };
        let mut m = model(Params { segments: num(1) as u32, ..Params::PAPER });
        let fp = path(&mut m, num(2), num(3));
        let pars: Vec<D> = match mode.as_str() {
            "path" => vec![],
            "fmu" => vec![D::MagneticLoad, D::FieldAngle],
            "all" => [D::MagneticLoad, D::FieldAngle].into_iter().chain(D::magnetisation(m.magnetisation_pattern().len())).collect(),
            _ => panic!("{usage}"),
        };
        if !pars.is_empty() {
            let s = m.critical_velocity_sensitivity(&fp, &pars).unwrap();
            println!("v_cr = {}, derivatives {:?}", s.v_cr, s.derivatives);
        } else {
            println!("v_cr = {:?}", fp.critical.v_cr);
        }
        return;
    }
    let cases = [
        ("S = 1, P = 10, alpha = pi/3 (flutter)", Params::PAPER, 10.0, std::f64::consts::FRAC_PI_3),
        ("S = 3, P = 8, alpha = 2 (flutter)", Params { segments: 3, ..Params::PAPER }, 8.0, 2.0),
        ("4 segments, P = 6, alpha = 0.8 (flutter)", four_segments(), 6.0, 0.8),
        ("S = 1, P = 35, alpha = pi/2 (fold)", Params::PAPER, 35.0, std::f64::consts::FRAC_PI_2),
        ("S = 1, P = 12.5, alpha = pi (snap, then flutter)", Params::PAPER, 12.5, std::f64::consts::PI),
    ];
    println!("Cost in units of one critical-velocity evaluation (the branch rule's path), thread CPU time, best of 5:\n");
    println!("| case | path (ms) | dvcr_dBa + dvcr_dalpha | dv_cr in all k parameters (k) | per extra parameter | central differences, k parameters | margin, all k | equilibrium and tip, all k |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, params, p, alpha) in cases {
        let mut m = model(params);
        let fp = path(&mut m, p, alpha);
        let t_path = best(|| path(&mut m, p, alpha));
        let fmu = [D::MagneticLoad, D::FieldAngle];
        let all: Vec<D> = fmu.into_iter().chain(D::magnetisation(m.magnetisation_pattern().len())).collect();
        let k = all.len();
        let t_fmu = best(|| m.critical_velocity_sensitivity(&fp, &fmu).unwrap());
        let t_all = best(|| m.critical_velocity_sensitivity(&fp, &all).unwrap());
        let t_one = best(|| m.critical_velocity_sensitivity(&fp, &fmu[..1]).unwrap());
        let marginal = (t_all - t_one) / (k - 1) as f64;
        // Central differences: two paths per parameter (the moved designs' paths cost as much).
        let t_fd = 2.0 * k as f64 * t_path;
        // The margin and the equilibrium at v = v_cr / 2 on the path.
        let v = 0.5 * fp.critical.v_cr.unwrap_or(30.0);
        let q = m.equilibrium_on_path(&fp, v, &PathOptions::default(), &mut DynamicSettle::default()).unwrap().q;
        let loads = Loads::steady(v, p, alpha);
        let t_margin = best(|| m.margin_sensitivity(&q, &loads, &all).unwrap());
        let t_static = best(|| m.static_sensitivity(&q, &loads, &all).unwrap());
        println!(
            "| {name} | {:.2} | {:.3} | {:.3} ({k}) | {:.4} | {:.0} | {:.3} | {:.4} |",
            1e3 * t_path,
            t_fmu / t_path,
            t_all / t_path,
            marginal / t_path,
            t_fd / t_path,
            t_margin / t_path,
            t_static / t_path
        );
    }
}
