//! The physics of the HMS pipe conveying fluid (docs/model.md), plain safe Rust with no FMI in it.
//!
//! [`Model`] holds a Galerkin discretisation (basis tables on a quadrature rule) and a reusable
//! workspace; the equations live in [`dynamics`] (mass matrix, forces), [`statics`],
//! [`stability`] and [`kinematics`].

pub mod basis;
pub mod branches;
pub mod control;
pub mod dynamics;
pub mod eigenvalues;
pub mod floor;
pub mod jacobian;
pub mod kinematics;
pub mod params;
pub mod quadrature;
pub mod residual;
pub mod sensitivity;
pub mod stability;
pub mod statics;
pub mod trig;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use params::{Loads, Magnetisation, ParamError, Params, Pattern, PhysicalPipe, Segment};
pub use quadrature::Kernels;
use quadrature::Quadrature;

/// Which form of the geometric nonlinearity to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Fidelity {
    /// The geometrically exact model (docs/model.md M6; paper eq. 21).
    #[default]
    Exact,
    /// The equation of motion with sin and cos Taylor-expanded and every term truncated
    /// consistently at third order in (theta, theta_t, theta_tt), as in Paidoussis & Semler.
    Cubic,
}

/// Size of the Galerkin discretisation and of the quadrature (docs/model.md, M17-M18).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Discretisation {
    /// Number of Galerkin modes N (eq. 23).
    pub modes: usize,
    /// Gauss-Legendre nodes per panel (0 = the default for N).
    pub nodes_per_panel: usize,
    /// Panels in each of the S magnetisation segments (0 = the default for N and S); unequal
    /// segments of a pattern get as many as keep every panel within `1 / (S panels_per_segment)`
    /// (`Quadrature::on_segments`).
    pub panels_per_segment: usize,
}

impl Discretisation {
    /// The default quadrature for N modes (resolved against the number of magnetisation
    /// segments when the model is built).
    pub fn for_modes(modes: usize) -> Discretisation {
        Discretisation { modes, nodes_per_panel: 0, panels_per_segment: 0 }
    }

    /// Replace the zeros ("default") by the measured defaults for S segments (M18).
    pub fn resolved(&self, segments: u32) -> Discretisation {
        let segments = segments.max(1) as usize;
        let per_segment =
            if self.panels_per_segment == 0 { default_panels(self.modes).div_ceil(segments).max(1) } else { self.panels_per_segment };
        let nodes =
            if self.nodes_per_panel == 0 { default_nodes_per_panel(self.modes, segments * per_segment) } else { self.nodes_per_panel };
        Discretisation { modes: self.modes, nodes_per_panel: nodes, panels_per_segment: per_segment }
    }
}

/// Default number of panels on [0, 1] for N modes with one segment: `ceil(N / 4)`.
pub fn default_panels(modes: usize) -> usize {
    modes.max(1).div_ceil(4)
}

/// Default total number of Gauss nodes on [0, 1] for N modes: `ceil((7N + 12) / 2)`, about
/// 3.5 per mode; the cheapest rule measured to keep the relative error of the acceleration
/// below 1e-6 for every N in 1..=32 in a severe state (tip angle 3.4-3.9 rad with large
/// rates; in the limit-cycle scenes the trace error is below 1e-10), docs/integrators.md,
/// `tests/quadrature_convergence.rs`.
pub fn default_total_nodes(modes: usize) -> usize {
    (7 * modes.max(1) + 12).div_ceil(2)
}

/// Default Gauss nodes per panel for N modes on `panels` panels in all: the default total
/// spread evenly, plus 2 per panel when the S segments force more panels than
/// [`default_panels`] (shorter panels of lower degree; measured for S = 2, 3).
pub fn default_nodes_per_panel(modes: usize, panels: usize) -> usize {
    let extra = if panels > default_panels(modes) { 2 } else { 0 };
    (default_total_nodes(modes).div_ceil(panels.max(1)) + extra).clamp(4, quadrature::MAX_NODES_PER_PANEL)
}

/// Errors of the physics core.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The mass matrix lost positive definiteness (only the truncated cubic model can).
    #[error("the mass matrix is not positive definite at this state (max |q| = {max_q:.3e})")]
    MassNotPositiveDefinite { max_q: f64 },
    /// A state or load produced a non-finite value.
    #[error("non-finite value in {what}")]
    NonFinite { what: &'static str },
    /// The state vector has the wrong length.
    #[error("state has {got} generalised coordinates, the model has {expected}")]
    WrongLength { expected: usize, got: usize },
}

/// A discretised pipe: basis values at the quadrature nodes plus a reusable workspace, so the
/// right-hand side allocates nothing.
#[derive(Debug, Clone)]
pub struct Model {
    params: Params,
    disc: Discretisation,
    fidelity: Fidelity,
    quad: Quadrature,
    /// phi_i(xi_k), row-major N x Q.
    phi: Vec<f64>,
    /// The same values node-major, Q x N (`phi_nodes[k * N + i]`).
    phi_nodes: Vec<f64>,
    /// Int_0^{xi_k} phi_i, row-major N x Q (used by the cubic model).
    phi_cum: Vec<f64>,
    /// phi_i(1).
    phi_tip: Vec<f64>,
    /// lambda_i^2 / 2.
    half_lambda_sq: Vec<f64>,
    /// chi_t(xi_k) = m cos phi, the tangential magnetisation at the nodes (M3; the paper's chi).
    chi_t: Vec<f64>,
    /// chi_n(xi_k) = m sin phi, the normal magnetisation at the nodes (M3).
    chi_n: Vec<f64>,
    /// Whether any chi_n is nonzero (if not, the magnetic terms are evaluated as the paper's,
    /// operation for operation).
    magnet_normal: bool,
    /// (1 - xi_k) * W_k.
    gravity_weight: Vec<f64>,
    ws: Workspace,
}

/// Scratch arrays of one evaluation.
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    pub th: Vec<f64>,
    pub w: Vec<f64>,
    pub s: Vec<f64>,
    pub c: Vec<f64>,
    pub tmp: Vec<f64>,
    /// Phi^c_i (exact) or B_i = Int phi_i th^2 (cubic), N x Q.
    pub cum_a: Vec<f64>,
    /// Phi^s_i (exact) or C_i = Int phi_i th (cubic), N x Q.
    pub cum_b: Vec<f64>,
    /// D_i = Int phi_i th^3 (cubic only), N x Q.
    pub cum_d: Vec<f64>,
    /// Integrands of the exact model's nested integrals, node-major Q x (2N + 2): at node k,
    /// `phi_i cos th` (i < N), `phi_i sin th`, `th_t^2 cos th`, `th_t^2 sin th`.
    pub integrands: Vec<f64>,
    /// Their cumulative integrals, the same layout: `Phi^c_i`, `Phi^s_i`, `Psi^c`, `Psi^s` (M13).
    pub cumulatives: Vec<f64>,
    /// The last alpha of the loads with its (sin, cos).
    pub alpha_trig: (f64, (f64, f64)),
    pub psi_c: Vec<f64>,
    pub psi_s: Vec<f64>,
    /// Transposed cumulative integrals of the inertia residual (src/model/residual.rs).
    pub adj_s: Vec<f64>,
    pub adj_c: Vec<f64>,
    /// sin, cos of theta at the nodes for `res_q`, kept by `inertia_residual` for `mass_times`.
    pub res_s: Vec<f64>,
    pub res_c: Vec<f64>,
    pub res_q: Vec<f64>,
    pub res_valid: bool,
    pub mass: DMatrix<f64>,
    /// `mass` holds the Cholesky factor of M(factor_q) (set by `acceleration`).
    pub factor_valid: bool,
    pub factor_q: Vec<f64>,
    pub force: DVector<f64>,
}

impl Model {
    /// Build the discretisation; every parameter is validated first.
    pub fn new(params: Params, disc: Discretisation, fidelity: Fidelity) -> Result<Model, ModelError> {
        params.validate()?;
        let disc = disc.resolved(params.magnetisation_segments() as u32);
        if disc.modes == 0 || disc.modes > basis::MAX_MODES {
            return Err(ParamError::OutOfRange { name: "N", value: disc.modes as f64, range: "[1, 32]" }.into());
        }
        let quad = match &params.magnetisation {
            Magnetisation::Alternating => Quadrature::new(params.segments, disc.panels_per_segment, disc.nodes_per_panel)?,
            Magnetisation::Pattern(p) => {
                let ends: Vec<f64> = p.segments().iter().map(|s| s.end).collect();
                Quadrature::on_segments(&ends, disc.panels_per_segment, disc.nodes_per_panel)?
            }
        };
        let (n, q) = (disc.modes, quad.len());
        let mut phi = vec![0.0; n * q];
        for i in 0..n {
            for k in 0..q {
                phi[i * q + k] = basis::phi(i + 1, quad.nodes[k]);
            }
        }
        let mut phi_cum = vec![0.0; n * q];
        for i in 0..n {
            quad.cumulative(&phi[i * q..(i + 1) * q], &mut phi_cum[i * q..(i + 1) * q]);
        }
        let (chi_t, chi_n): (Vec<f64>, Vec<f64>) = (0..q).map(|k| params.segment_magnetisation(quad.segment_of_node(k))).unzip();
        let magnet_normal = chi_n.iter().any(|&x| x != 0.0);
        let gravity_weight = quad.nodes.iter().zip(&quad.weights).map(|(x, w)| (1.0 - x) * w).collect();
        let ws = Workspace {
            th: vec![0.0; q],
            w: vec![0.0; q],
            s: vec![0.0; q],
            c: vec![0.0; q],
            tmp: vec![0.0; q],
            cum_a: vec![0.0; n * q],
            cum_b: vec![0.0; n * q],
            cum_d: vec![0.0; n * q],
            integrands: vec![0.0; q * (2 * n + 2)],
            cumulatives: vec![0.0; q * (2 * n + 2)],
            alpha_trig: (0.0, (0.0, 1.0)),
            psi_c: vec![0.0; q],
            psi_s: vec![0.0; q],
            adj_s: vec![0.0; q],
            adj_c: vec![0.0; q],
            res_s: vec![0.0; q],
            res_c: vec![0.0; q],
            res_q: vec![0.0; n],
            res_valid: false,
            mass: DMatrix::zeros(n, n),
            factor_valid: false,
            factor_q: vec![0.0; n],
            force: DVector::zeros(n),
        };
        Ok(Model {
            params,
            disc,
            fidelity,
            quad,
            phi_nodes: (0..q * n).map(|x| phi[(x % n) * q + x / n]).collect(),
            phi,
            phi_cum,
            phi_tip: (1..=n).map(basis::phi_at_tip).collect(),
            half_lambda_sq: (1..=n).map(|r| 0.5 * basis::lambda(r).powi(2)).collect(),
            chi_t,
            chi_n,
            magnet_normal,
            gravity_weight,
            ws,
        })
    }

    /// The paper's model: paper groups, N = 3, exact geometry, default quadrature.
    pub fn paper() -> Model {
        Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Exact).expect("paper parameters are valid")
    }

    /// Number of Galerkin modes N.
    pub fn modes(&self) -> usize {
        self.disc.modes
    }

    /// Run the portable or the AVX build of the right-hand side's hot loops ([`Kernels`]; the
    /// fastest the CPU has by default, the same bits either way); returns the build in use.
    pub fn set_kernels(&mut self, kernels: Kernels) -> Kernels {
        self.quad.set_kernels(kernels)
    }

    /// The structural groups.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The discretisation.
    pub fn discretisation(&self) -> &Discretisation {
        &self.disc
    }

    /// Exact or cubic-Taylor geometry.
    pub fn fidelity(&self) -> Fidelity {
        self.fidelity
    }

    /// The quadrature rule.
    pub fn quadrature(&self) -> &Quadrature {
        &self.quad
    }

    /// `lambda_i^2 / 2`, the diagonal bending stiffness (docs/model.md M8).
    pub fn half_lambda_sq(&self) -> &[f64] {
        &self.half_lambda_sq
    }

    fn check_len(&self, q: &[f64]) -> Result<(), ModelError> {
        if q.len() != self.disc.modes {
            return Err(ModelError::WrongLength { expected: self.disc.modes, got: q.len() });
        }
        Ok(())
    }

    /// theta at the nodes (stored in the workspace) and theta(1) for coordinates q (eq. 23).
    #[inline(always)]
    fn fill_theta(&mut self, q: &[f64]) -> f64 {
        let nq = self.quad.len();
        let th = &mut self.ws.th;
        let mut rows = self.phi.chunks_exact(nq).zip(q);
        if let Some((row, &q0)) = rows.next() {
            for (t, r) in th.iter_mut().zip(row) {
                *t = r * q0;
            }
        }
        for (row, &qi) in rows {
            for (t, r) in th.iter_mut().zip(row) {
                *t += r * qi;
            }
        }
        q.iter().zip(&self.phi_tip).map(|(a, b)| a * b).sum()
    }
}
