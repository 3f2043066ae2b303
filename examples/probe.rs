use magpipe::model::stability::CriticalOptions;
use magpipe::model::*;
fn main() {
    let mut m = Model::paper();
    let t = std::time::Instant::now();
    let c = m.critical_velocity(0.0, 0.0, CriticalOptions::default()).unwrap();
    println!(
        "P=0: {:?} {:?} {:?} in {:?}",
        c.v_cr,
        c.report.as_ref().map(|r| (r.mode, r.kind, r.frequency)),
        c.unstable_at_rest,
        t.elapsed()
    );
    let mut m0 = Model::new(Params { mu: 0.0, ..Params::PAPER }, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
    let c = m0.critical_velocity(0.0, 0.0, CriticalOptions::default()).unwrap();
    println!("mu=0: {:?}", c.v_cr);
    for n in [4, 6, 8] {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
        println!("N={n}: {:?}", m.critical_velocity(0.0, 0.0, CriticalOptions::default()).unwrap().v_cr);
    }
    for a in [0.0, 1.0, 2.0, 3.0] {
        let alpha = a * std::f64::consts::PI / 3.0;
        let c = m.critical_velocity(10.0, alpha, CriticalOptions::default()).unwrap();
        println!("P=10 alpha={a}pi/3: {:?} rest {} mode {:?}", c.v_cr, c.unstable_at_rest, c.report.map(|r| r.mode));
    }
}
