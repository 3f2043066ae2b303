//! Benchmark of the physics core: one right-hand side (acceleration) versus N and quadrature
//! nodes, a static solve, and v_cr. Prints a table; run with `cargo bench --bench core`.

use std::hint::black_box;
use std::time::Instant;

use magpipe::model::branches::PathOptions;
use magpipe::model::floor::{FloorPiece, RhsFloor};
use magpipe::model::stability::CriticalOptions;
use magpipe::model::{Discretisation, Fidelity, Kernels, Loads, Model, Params};
use magpipe::simulation::DynamicSettle;

/// Median over `rounds` of the mean time per call of `f` over `reps` calls, in nanoseconds.
fn time_ns(rounds: usize, reps: usize, mut f: impl FnMut()) -> f64 {
    let mut samples: Vec<f64> = (0..rounds)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            t.elapsed().as_nanos() as f64 / reps as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[rounds / 2]
}

fn limit_cycle_state(n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (1..=n).map(|r| 0.8 * if r % 2 == 1 { 1.0 } else { -1.0 } / (r * r) as f64).collect();
    let p = (1..=n).map(|r| 5.0 / (r * r) as f64).collect();
    (q, p)
}

fn main() {
    let loads = Loads::steady(10.0, 10.0, std::f64::consts::FRAC_PI_3);
    println!("# right-hand side (q_tt = -M^-1 N), exact model, default quadrature");
    println!("{:>4} {:>7} {:>10} {:>12}", "N", "nodes", "ns/call", "ns/(node)");
    for n in [1usize, 2, 3, 4, 6, 8, 12, 16, 24] {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
        let (q, p) = limit_cycle_state(n);
        let mut a = vec![0.0; n];
        let reps = (400_000 / (n * n)).max(2000);
        let t = time_ns(7, reps, || m.acceleration(black_box(&q), black_box(&p), &loads, &mut a).unwrap());
        let nodes = m.quadrature().len();
        println!("{n:>4} {nodes:>7} {t:>10.0} {:>12.1}", t / nodes as f64);
    }
    println!("\n# the right-hand side against its floor (src/model/floor.rs): ns per call of each piece, the");
    println!("# floor the sum (cumulatives: the faster of the model's kernel and dgemm), and the ratio");
    println!(
        "{:>4} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>6}",
        "N", "nodes", "sincos", "cum", "dgemm", "assembly", "loops", "chol", "floor", "RHS", "portable", "ratio"
    );
    for n in [1usize, 2, 3, 4, 6, 8, 12, 16, 24] {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
        let (q, p) = limit_cycle_state(n);
        let mut a = vec![0.0; n];
        let reps = (400_000 / (n * n)).max(2000);
        let mut floor = RhsFloor::new(&m);
        let mut piece = |x: FloorPiece| time_ns(7, reps, || floor.run(x));
        let (sc, cum, gemm, asm, loops, chol) = (
            piece(FloorPiece::SinCos),
            piece(FloorPiece::Cumulatives),
            piece(FloorPiece::CumulativesGemm),
            piece(FloorPiece::Assembly),
            piece(FloorPiece::AssemblyLoops).min(piece(FloorPiece::AssemblyModel)),
            piece(FloorPiece::Factorisation),
        );
        let total = sc + cum.min(gemm) + asm.min(loops) + chol;
        let t = time_ns(7, reps, || m.acceleration(black_box(&q), black_box(&p), &loads, &mut a).unwrap());
        m.set_kernels(Kernels::Portable);
        let tp = time_ns(7, reps, || m.acceleration(black_box(&q), black_box(&p), &loads, &mut a).unwrap());
        let nodes = m.quadrature().len();
        println!(
            "{n:>4} {nodes:>7} {sc:>8.0} {cum:>8.0} {gemm:>8.0} {asm:>8.0} {loops:>8.0} {chol:>8.0} {total:>8.0} {t:>9.0} {tp:>9.0} {:>6.2}",
            t / total
        );
    }
    println!("\n# Radau's Newton from N = 6 on: inertia residual M(q)a + N and the product M(q)d, against the right-hand side");
    println!("{:>4} {:>10} {:>12} {:>12}", "N", "RHS ns", "residual ns", "M d ns");
    for n in [3usize, 6, 8, 12, 16, 24] {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
        let (q, p) = limit_cycle_state(n);
        let (mut a, mut r, mut md) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let reps = (400_000 / (n * n)).max(2000);
        let t_rhs = time_ns(7, reps, || m.acceleration(black_box(&q), black_box(&p), &loads, &mut a).unwrap());
        let t_res = time_ns(7, reps, || {
            m.inertia_residual(black_box(&q), black_box(&p), &a, &loads, &mut r).unwrap();
        });
        let t_md = time_ns(7, reps, || {
            m.mass_times(black_box(&q), &p, &mut md).unwrap();
        });
        println!("{n:>4} {t_rhs:>10.0} {t_res:>12.0} {t_md:>12.0}");
    }
    println!("\n# right-hand side at N = 3 versus the quadrature (panels x nodes per panel)");
    for (panels, nodes) in [(1usize, 8usize), (1, 12), (1, 16), (2, 8), (2, 10), (2, 12), (3, 10), (4, 8)] {
        let mut m =
            Model::new(Params::PAPER, Discretisation { modes: 3, nodes_per_panel: nodes, panels_per_segment: panels }, Fidelity::Exact)
                .unwrap();
        let (q, p) = limit_cycle_state(3);
        let mut a = vec![0.0; 3];
        let t = time_ns(7, 100_000, || m.acceleration(black_box(&q), black_box(&p), &loads, &mut a).unwrap());
        println!("  {panels} x {nodes:>2} = {:>3} nodes: {t:>6.0} ns", panels * nodes);
    }
    println!("\n# cubic-Taylor versus exact at N = 3 (default quadrature)");
    for fidelity in [Fidelity::Exact, Fidelity::Cubic] {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(3), fidelity).unwrap();
        let (q, p) = limit_cycle_state(3);
        let mut a = vec![0.0; 3];
        let t = time_ns(7, 100_000, || m.acceleration(black_box(&q), black_box(&p), &loads, &mut a).unwrap());
        println!("  {fidelity:?}: {t:.0} ns");
    }
    println!("\n# Jacobian of the acceleration: analytic versus 2N central differences");
    for n in [3usize, 6, 12] {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
        let (q, p) = limit_cycle_state(n);
        let t_jac = time_ns(5, (20_000 / (n * n)).max(50), || {
            black_box(m.acceleration_jacobian(black_box(&q), &p, &loads).unwrap());
        });
        let mut a = vec![0.0; n];
        let t_rhs = time_ns(5, (100_000 / (n * n)).max(200), || m.acceleration(black_box(&q), &p, &loads, &mut a).unwrap());
        println!(
            "  N = {n:>2}: analytic {:.1} us, finite differences (4N right-hand sides) {:.1} us",
            t_jac / 1e3,
            4.0 * n as f64 * t_rhs / 1e3
        );
    }
    println!("\n# statics and stability at N = 3");
    let mut m = Model::paper();
    let t = time_ns(5, 2000, || {
        black_box(m.static_equilibrium(&Loads::steady(5.0, 10.0, 1.0), None).unwrap());
    });
    println!("  static equilibrium by continuation from straight (v = 5, P = 10): {:.1} us", t / 1e3);
    let warm = m.static_equilibrium(&Loads::steady(5.0, 10.0, 1.0), None).unwrap().q;
    let t = time_ns(5, 5000, || {
        black_box(m.static_equilibrium(&Loads::steady(5.01, 10.0, 1.0), Some(&warm)).unwrap());
    });
    println!("  warm-started static equilibrium: {:.1} us", t / 1e3);
    let mut jac = nalgebra::DMatrix::zeros(3, 3);
    let t_plain = time_ns(5, 20_000, || {
        black_box(m.static_residual(black_box(&warm), &Loads::steady(5.0, 10.0, 1.0), None).unwrap());
    });
    let t_jac = time_ns(5, 20_000, || {
        black_box(m.static_residual(black_box(&warm), &Loads::steady(5.0, 10.0, 1.0), Some(&mut jac)).unwrap());
    });
    println!("  static residual K(q): {:.2} us, with its Jacobian {:.2} us", t_plain / 1e3, t_jac / 1e3);
    let t = time_ns(5, 2000, || {
        black_box(m.stability_at(&warm, &Loads::steady(5.0, 10.0, 1.0)).unwrap());
    });
    println!("  eigenvalues at an equilibrium: {:.1} us", t / 1e3);
    for (p, alpha) in [(0.0, 0.0), (10.0, std::f64::consts::FRAC_PI_3)] {
        let t = time_ns(5, 20, || {
            black_box(m.critical_velocity(p, alpha, CriticalOptions::default()).unwrap());
        });
        println!("  v_cr, straight-branch scan without the branch rule (P = {p}, alpha = {alpha:.3}): {:.2} ms", t / 1e6);
    }
    println!("\n# the branch rule at N = 3 (src/model/branches/): v_cr along the path, as the FMU's critical_velocity");
    let pi = std::f64::consts::PI;
    let opts = PathOptions::default();
    for (s, p, alpha, what) in [
        (1, 0.0, 0.0, "unique branch"),
        (1, 10.0, std::f64::consts::FRAC_PI_3, "unique branch"),
        (1, 15.0, 2.3, "unique branch"),
        (1, 10.0, pi, "branch points in P and in v"),
        (2, 12.5, pi, "two branch points in v"),
        (1, 15.0, pi, "branch point in P, fold in v, nothing stable past it"),
        (1, 12.5, pi, "branch point, fold, a jump (dynamics)"),
    ] {
        let mut m = Model::new(Params { segments: s, ..Params::PAPER }, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
        let c = m.path_critical_velocity(p, alpha, 30.0, &opts, &mut DynamicSettle::default()).unwrap();
        let t = time_ns(5, 10, || {
            black_box(m.path_critical_velocity(p, alpha, 30.0, &opts, &mut DynamicSettle::default()).unwrap());
        });
        println!(
            "  S = {s}, P = {p}, alpha = {alpha:.3} ({what}): v_cr = {:.4} ({:?}), {:.2} ms",
            c.v_cr.unwrap_or(f64::NAN),
            c.kind,
            t / 1e6
        );
    }
}
