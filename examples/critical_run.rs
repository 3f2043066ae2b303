//! One critical-velocity computation, for instruction counts under callgrind:
//! `valgrind --tool=callgrind target/release/examples/critical_run path|scan S P ALPHA`
//! (`path`: the branch rule, the FMU's critical_velocity; `scan`: the straight-branch scan).

use magpipe::model::branches::PathOptions;
use magpipe::model::{Discretisation, Fidelity, Model, Params};
use magpipe::simulation::DynamicSettle;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: critical_run path|scan S P ALPHA";
    let num = |i: usize| -> f64 { args.get(i).and_then(|a| a.parse().ok()).expect(usage) };
    let (s, p, alpha) = (num(1) as u32, num(2), num(3));
    let mut m = Model::new(Params { segments: s, ..Params::PAPER }, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
    let v_cr = match args.first().map(String::as_str) {
        Some("path") => m.path_critical_velocity(p, alpha, 30.0, &PathOptions::default(), &mut DynamicSettle::default()).unwrap().v_cr,
        Some("scan") => m.critical_velocity(p, alpha, Default::default()).unwrap().v_cr,
        _ => panic!("{usage}"),
    };
    println!("v_cr = {v_cr:?}");
}
