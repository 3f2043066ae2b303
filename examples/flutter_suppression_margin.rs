//! How far above the open-loop critical velocity the library's tip tracker (src/controller/)
//! keeps the pipe stable: at the field Ba = 40 mT, alpha = 0.8 rad (S = 1), for v from 1.05 to
//! 1.5 v_cr, the tracker is designed at the unstable equilibrium of v with its tip as the set
//! point, the pipe starts there with q1 kicked by `kick` rad, and the tip's distance from the
//! equilibrium is printed every 4 s for 20 s, with the loop open and closed. The figures of
//! docs/control.md: `cargo run --release --example flutter_suppression_margin -- [kick]`.

use magpipe::analysis::OutputAnalysis;
use magpipe::controller::design::{TipTrackerDesign, Weights};
use magpipe::controller::law::{Limits, TipTracker};
use magpipe::fmu::variables::start::{P_PER_BA, T0};
use magpipe::model::branches::PathOptions;
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::{DynamicSettle, SimConfig, Simulation};

fn main() {
    let kick: f64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(0.05);
    let (ba, alpha, h) = (0.04, 0.8, 0.01);
    let p = P_PER_BA * ba;
    let v_cr = OutputAnalysis::new(&SimConfig::default()).unwrap().critical(&Loads::steady(0.0, p, alpha)).unwrap().critical_velocity;
    println!("open-loop v_cr = {v_cr:.4} at Ba = {ba} T, alpha = {alpha} rad; q1 kicked by {kick} rad");
    println!("| v / v_cr | growth rate open (1/tau) | closed loop: |eta1 - eta1_s| at 4, 8, ..., 20 s | open loop |");
    for f in [1.05, 1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.4, 1.5] {
        let v = f * v_cr;
        let mut model = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
        let loads = Loads::steady(v, p, alpha);
        let eq = model.path_equilibrium(&loads, &PathOptions::default(), &mut DynamicSettle::default()).unwrap();
        let growth = model.stability_at(&eq.q, &loads).unwrap().max_real;
        let ss = model.state_space(&eq.q, &loads).unwrap().in_seconds(T0, [1.0, P_PER_BA, 1.0], [1.0, 1.0, 1.0]);
        let target = ss.y_s[1];
        let design = TipTrackerDesign::new(&ss, [ba, alpha], h, 0.0, &Weights::DEFAULT).unwrap();
        let mut ctrl =
            TipTracker::new(design, Limits { lower: [0.0, -std::f64::consts::FRAC_PI_2], upper: [0.08, std::f64::consts::FRAC_PI_2] });
        let mut closed = Simulation::new(SimConfig::default()).unwrap();
        closed.set_loads(v, p, alpha, false).unwrap();
        closed.start_at_equilibrium().unwrap();
        let mut q = closed.q().to_vec();
        q[0] += kick;
        closed.set_coordinates(&q, &vec![0.0; q.len()]).unwrap();
        let mut open = closed.clone();
        let (mut c, mut o) = (Vec::new(), Vec::new());
        for k in 1..=2000 {
            let tip = closed.tip().unwrap();
            let u = ctrl.update([tip.zeta1, tip.eta1, tip.theta1], target);
            closed.set_loads(v, P_PER_BA * u[0], u[1], true).unwrap();
            closed.advance(h / T0).unwrap();
            open.advance(h / T0).unwrap();
            if k % 400 == 0 {
                c.push(format!("{:.1e}", (closed.tip().unwrap().eta1 - target).abs()));
                o.push(format!("{:.2}", (open.tip().unwrap().eta1 - target).abs()));
            }
        }
        println!("| {f} | {growth:.2} | {} | {} |", c.join(", "), o.join(", "));
    }
}
