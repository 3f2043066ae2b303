//! The irreducible work of one right-hand side of the exact model at N modes, for benchmarks
//! (`cargo bench --bench core`, `examples/rhs_loop.rs`): sin and cos at the Q nodes, the 2N + 2
//! cumulative integrals (M13) as one matrix product a panel, the Gram mass matrix (M12) and the
//! force's contraction (M14) as matrix products over the nodes, and the Cholesky factorisation
//! and solve of `M q_tt = -N`. Each piece is done the fastest way at hand, whatever its rounding:
//! the products by `matrixmultiply` (which uses fused multiply-adds where the CPU has them) or by
//! plain loops, the cumulatives also by the model's own kernel, whichever is faster, so the floor
//! is a bound, not a second model.

use super::{trig, Model};

/// One piece of the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloorPiece {
    /// sin and cos at every node.
    SinCos,
    /// The 2N + 2 cumulative integrals, by the model's kernel.
    Cumulatives,
    /// The same as one general matrix product a panel (`matrixmultiply::dgemm`).
    CumulativesGemm,
    /// `M = G^T W G` (G the N cumulatives of cos and of sin stacked, 2Q x N) and
    /// `f = [Phi^c Phi^s phi]^T y` (one product of 3Q x N by 3Q), by `dgemm`.
    Assembly,
    /// The same products as plain loops over the nodes (rank-one updates of the lower triangle).
    AssemblyLoops,
    /// The same by the model's own assembly (fixed-size loops for N <= 8, tiles beyond).
    AssemblyModel,
    /// The Cholesky factorisation of M and the solve, at N x N.
    Factorisation,
}

/// Inputs and outputs of the floor's pieces at the sizes of a model.
#[derive(Debug, Clone)]
pub struct RhsFloor {
    model: Model,
    theta: Vec<f64>,
    s: Vec<f64>,
    c: Vec<f64>,
    integrands: Vec<f64>,
    cumulatives: Vec<f64>,
    /// The panel's reference cumulative matrix, row-major (for dgemm).
    reference: Vec<f64>,
    stacked: Vec<f64>,
    mass: Vec<f64>,
    coefficients: Vec<f64>,
    force: Vec<f64>,
    factor: Vec<f64>,
}

impl RhsFloor {
    /// The floor at the model's N and quadrature, with smooth made-up node values.
    pub fn new(model: &Model) -> RhsFloor {
        let mut model = model.clone();
        let (q, p): (Vec<f64>, Vec<f64>) = (1..=model.modes()).map(|r| (0.8 / (r * r) as f64, 5.0 / (r * r) as f64)).unzip();
        let mut a = vec![0.0; q.len()];
        model.acceleration(&q, &p, &super::Loads::steady(10.0, 10.0, 1.0), &mut a).expect("a state of the limit cycle");
        let quad = model.quadrature();
        let (n, nq) = (model.modes(), quad.len());
        let m = 2 * n + 2;
        let p = quad.per_panel;
        let reference = (0..p * p).map(|x| quad.reference_entry(x / p, x % p)).collect();
        let mut mass = vec![0.0; n * n];
        for i in 0..n {
            mass[i * n + i] = 1.0 + i as f64;
        }
        RhsFloor {
            theta: quad.nodes.iter().map(|x| 2.0 * x - 0.5 * x * x).collect(),
            s: vec![0.0; nq],
            c: vec![0.0; nq],
            integrands: (0..nq * m).map(|k| ((k * 37) % 19) as f64 / 9.0 - 1.0).collect(),
            cumulatives: vec![0.0; nq * m],
            reference,
            stacked: (0..2 * nq * n).map(|k| ((k * 13) % 17) as f64 / 8.0 - 1.0).collect(),
            factor: mass.clone(),
            mass,
            coefficients: (0..3 * nq).map(|k| ((k * 7) % 11) as f64 / 5.0 - 1.0).collect(),
            force: vec![0.0; n],
            model,
        }
    }

    /// Do one piece once.
    pub fn run(&mut self, piece: FloorPiece) {
        let (n, nq) = (self.model.modes(), self.model.quadrature().len());
        let m = 2 * n + 2;
        match piece {
            FloorPiece::SinCos => trig::sincos_all(&self.theta, &mut self.s, &mut self.c),
            FloorPiece::Cumulatives => self.model.quadrature().cumulative_columns(&self.integrands, &mut self.cumulatives, m),
            FloorPiece::CumulativesGemm => {
                let p = self.model.quadrature().per_panel;
                for panel in 0..nq / p {
                    let at = panel * p * m;
                    // SAFETY: R is p x p, the panel's f and out p x m, all row-major in bounds.
                    unsafe {
                        matrixmultiply::dgemm(
                            p,
                            p,
                            m,
                            1.0,
                            self.reference.as_ptr(),
                            p as isize,
                            1,
                            self.integrands[at..].as_ptr(),
                            m as isize,
                            1,
                            0.0,
                            self.cumulatives[at..].as_mut_ptr(),
                            m as isize,
                            1,
                        );
                    }
                }
            }
            FloorPiece::Assembly => {
                // SAFETY: stacked is 2Q x N, mass N x N, coefficients 3Q; all row-major in bounds.
                unsafe {
                    let g = self.stacked.as_ptr();
                    matrixmultiply::dgemm(
                        n,
                        2 * nq,
                        n,
                        1.0,
                        g,
                        1,
                        n as isize,
                        g,
                        n as isize,
                        1,
                        0.0,
                        self.mass.as_mut_ptr(),
                        n as isize,
                        1,
                    );
                    matrixmultiply::dgemm(
                        n,
                        2 * nq,
                        1,
                        1.0,
                        g,
                        1,
                        n as isize,
                        self.coefficients.as_ptr(),
                        1,
                        1,
                        0.0,
                        self.force.as_mut_ptr(),
                        1,
                        1,
                    );
                }
            }
            FloorPiece::AssemblyLoops => {
                self.mass.fill(0.0);
                self.force.fill(0.0);
                let (a, b) = self.stacked.split_at(nq * n);
                for (k, ((ak, bk), y)) in a.chunks_exact(n).zip(b.chunks_exact(n)).zip(self.coefficients.chunks_exact(3)).enumerate() {
                    let w = self.model.quadrature().weights[k];
                    for (j, col) in self.mass.chunks_exact_mut(n).enumerate() {
                        let (wa, wb) = (w * ak[j], w * bk[j]);
                        for ((x, ai), bi) in col[j..].iter_mut().zip(&ak[j..]).zip(&bk[j..]) {
                            *x += wa * ai + wb * bi;
                        }
                    }
                    for ((f, ai), bi) in self.force.iter_mut().zip(ak).zip(bk) {
                        *f += ai * y[0] + bi * y[1] + y[2];
                    }
                }
            }
            FloorPiece::AssemblyModel => self.model.reassemble(),
            FloorPiece::Factorisation => {
                self.factor.copy_from_slice(&self.mass);
                self.force.copy_from_slice(&self.coefficients[..n]);
                for i in 0..n {
                    self.factor[i * n + i] += 2.0 * n as f64 * nq as f64;
                }
                let ok = super::dynamics::cholesky_in_place(&mut self.factor, n);
                debug_assert!(ok);
                super::dynamics::cholesky_solve(&self.factor, n, &mut self.force);
            }
        }
        std::hint::black_box(&mut *self);
    }
}
