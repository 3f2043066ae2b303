//! Calls the default N = 3 right-hand side 20,000 times (for profilers such as callgrind).
use magpipe::model::{Loads, Model};
fn main() {
    let mut m = Model::paper();
    let (q, p) = ([0.8, -0.2, 0.09], [5.0, -1.25, 0.55]);
    let loads = Loads::steady(10.0, 10.0, 1.0);
    let mut a = [0.0; 3];
    for _ in 0..20_000 {
        m.acceleration(std::hint::black_box(&q), std::hint::black_box(&p), &loads, &mut a).unwrap();
    }
    println!("{a:?}");
}
