//! Calls the right-hand side of the default discretisation for N modes (default 3), or one piece
//! of its floor (src/model/floor.rs), many times, for profilers and instruction counts
//! (callgrind; `cargo xtask rhs-budget`):
//! `cargo run --release --example rhs_loop -- [N] [calls] [rhs|portable|sincos|cumulatives|gemm|assembly|loops|model-assembly|factorisation]`.
use magpipe::model::floor::{FloorPiece, RhsFloor};
use magpipe::model::{Discretisation, Fidelity, Kernels, Loads, Model, Params};
fn main() {
    let arg = |i: usize, d: usize| std::env::args().nth(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (n, calls) = (arg(1, 3), arg(2, 20_000));
    let mode = std::env::args().nth(3).unwrap_or_else(|| "rhs".into());
    let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).expect("valid N");
    let piece = match mode.as_str() {
        "rhs" => None,
        "portable" => {
            m.set_kernels(Kernels::Portable);
            None
        }
        "sincos" => Some(FloorPiece::SinCos),
        "cumulatives" => Some(FloorPiece::Cumulatives),
        "gemm" => Some(FloorPiece::CumulativesGemm),
        "assembly" => Some(FloorPiece::Assembly),
        "loops" => Some(FloorPiece::AssemblyLoops),
        "model-assembly" => Some(FloorPiece::AssemblyModel),
        "factorisation" => Some(FloorPiece::Factorisation),
        other => panic!("unknown mode {other}"),
    };
    if let Some(piece) = piece {
        let mut floor = RhsFloor::new(&m);
        for _ in 0..calls {
            floor.run(piece);
        }
        return;
    }
    let q: Vec<f64> = (1..=n).map(|r| 0.8 * (-0.25f64).powi(r as i32 - 1)).collect();
    let p: Vec<f64> = (1..=n).map(|r| 5.0 * (-0.25f64).powi(r as i32 - 1)).collect();
    let loads = Loads::steady(10.0, 10.0, 1.0);
    let mut a = vec![0.0; n];
    for _ in 0..calls {
        m.acceleration(std::hint::black_box(&q), std::hint::black_box(&p), &loads, &mut a).unwrap();
    }
    println!("{a:?}");
}
