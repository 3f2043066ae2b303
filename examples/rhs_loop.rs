//! Calls the right-hand side of the default discretisation for N modes (default 3) many times
//! (for profilers such as perf or callgrind): `cargo run --release --example rhs_loop -- [N] [calls]`.
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
fn main() {
    let arg = |i: usize, d: usize| std::env::args().nth(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (n, calls) = (arg(1, 3), arg(2, 20_000));
    let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).expect("valid N");
    let q: Vec<f64> = (1..=n).map(|r| 0.8 * (-0.25f64).powi(r as i32 - 1)).collect();
    let p: Vec<f64> = (1..=n).map(|r| 5.0 * (-0.25f64).powi(r as i32 - 1)).collect();
    let loads = Loads::steady(10.0, 10.0, 1.0);
    let mut a = vec![0.0; n];
    for _ in 0..calls {
        m.acceleration(std::hint::black_box(&q), std::hint::black_box(&p), &loads, &mut a).unwrap();
    }
    println!("{a:?}");
}
