//! How messages name the loads, the analysis outputs and the reasons of failures: MagPipe.fmu in
//! the model's quantities (v, P, alpha, critical_velocity: the Display of the typed errors),
//! MagPipePhysical.fmu in its own variables and units (U in m/s, Ba in T, alpha in rad,
//! critical_flow_speed), the numbers converted with the pipe's `U_per_v`, `P_per_Ba` and `T0`.
//! The typed errors of the model, the simulation and the analyses are rendered here for
//! MagPipePhysical, variant by variant; what names no load passes through as it is.

use super::error::FmuError;
use crate::analysis::{AnalysisError, Note, Tracked};
use crate::model::branches::{BranchError, SEARCH_VERIFIED_P};
use crate::model::params::Num;
use crate::model::sensitivity::SensitivityError;
use crate::model::stability::StabilityError;
use crate::model::statics::StaticsError;
use crate::model::{Loads, ModelError, ParamError};
use crate::simulation::SimError;

/// MagPipePhysical's scales between the model's loads and its inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// U / v (m/s).
    pub u_per_v: f64,
    /// P / Ba (1/T).
    pub p_per_ba: f64,
    /// t / tau (s).
    pub t0: f64,
}

/// The bound of an input of MagPipePhysical that the model's range of a load is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    pub input: &'static str,
    pub bound: f64,
    pub unit: &'static str,
    /// The bound from the scales (`100 U_per_v`).
    pub how: &'static str,
}

impl Limit {
    /// `|U| <= 131.069 m/s (100 U_per_v)`.
    pub fn text(&self) -> String {
        format!("|{}| <= {} {} ({})", self.input, Num(six(self.bound)), self.unit, self.how)
    }
}

/// The names and units of one FMU's messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Units {
    /// None: MagPipe's names; Some: MagPipePhysical's, with its scales.
    pub physical: Option<Scales>,
}

/// `x` to six significant digits, for a message.
pub fn six(x: f64) -> f64 {
    format!("{x:.5e}").parse().unwrap_or(x)
}

impl Units {
    /// MagPipe.fmu's names.
    pub const REGULAR: Units = Units { physical: None };

    /// The flow velocity: `v = 3` or `U = 3.93 m/s`.
    pub fn flow(&self, v: f64) -> String {
        match self.physical {
            None => format!("v = {v}"),
            Some(s) => format!("U = {} m/s", Num(six(v * s.u_per_v))),
        }
    }

    /// The magnetic load: `P = 10` or `Ba = 0.0414 T`.
    pub fn magnetic(&self, p: f64) -> String {
        match self.physical {
            None => format!("P = {p}"),
            Some(s) if s.p_per_ba != 0.0 => format!("Ba = {} T", Num(six(p / s.p_per_ba))),
            // A pipe without remanence feels no field: every Ba gives P = 0.
            Some(_) => "Ba = any (P_per_Ba = 0)".into(),
        }
    }

    /// The loads: `v = .., P = .., alpha = ..` or `U = .. m/s, Ba = .. T, alpha = .. rad`.
    pub fn loads(&self, v: f64, p: f64, alpha: f64) -> String {
        match self.physical {
            None => format!("v = {v}, P = {p}, alpha = {alpha}"),
            Some(_) => format!("{}, {}, alpha = {} rad", self.flow(v), self.magnetic(p), Num(alpha)),
        }
    }

    /// The loads of a [`Loads`].
    pub fn of(&self, l: &Loads) -> String {
        self.loads(l.v, l.p, l.alpha)
    }

    /// The field alone: `P = .., alpha = ..` or `Ba = .. T, alpha = .. rad`.
    pub fn field(&self, p: f64, alpha: f64) -> String {
        match self.physical {
            None => format!("P = {p}, alpha = {alpha}"),
            Some(_) => format!("{}, alpha = {} rad", self.magnetic(p), Num(alpha)),
        }
    }

    /// The name of the critical velocity output and of its error estimate.
    pub fn critical_names(&self) -> (&'static str, &'static str) {
        match self.physical {
            None => ("critical_velocity", "critical_velocity_error"),
            Some(_) => ("critical_flow_speed", "critical_flow_speed_error"),
        }
    }

    /// The names of the derivatives of the critical velocity in Ba and in alpha.
    pub fn derivative_names(&self) -> (&'static str, &'static str) {
        match self.physical {
            None => ("dvcr_dBa", "dvcr_dalpha"),
            Some(_) => ("dUcr_dBa", "dUcr_dalpha"),
        }
    }

    /// The critical velocity output with its value: `critical_velocity = 30` or
    /// `critical_flow_speed = 39.3 m/s`.
    pub fn critical(&self, v_cr: f64) -> String {
        match self.physical {
            None => format!("critical_velocity = {}", Num(v_cr)),
            Some(s) => format!("critical_flow_speed = {} m/s", Num(six(v_cr * s.u_per_v))),
        }
    }

    /// A flow velocity as the critical output reads it: `.. (dimensionless)` or `.. m/s`.
    pub fn speed(&self, v: f64) -> String {
        match self.physical {
            None => format!("{v:.2e}"),
            Some(s) => format!("{:.2e} m/s", v * s.u_per_v),
        }
    }

    /// A tracker's note (logSolver).
    pub fn note(&self, n: &Note) -> String {
        if self.physical.is_none() {
            return n.to_string();
        }
        let (v, p, alpha) = n.loads;
        let (what, at) = match n.what {
            Tracked::CriticalVelocity => ("critical_flow_speed", self.field(p, alpha)),
            Tracked::Census => ("stable_equilibria", self.loads(v, p, alpha)),
            Tracked::Equilibrium => ("the followed equilibrium", self.loads(v, p, alpha)),
        };
        format!("N = {}: {what} at {at}: {}; the full search is run", n.modes, n.why)
    }

    /// The input that gives the model's load `name` (as [`Loads::validate`] names it): its name,
    /// the bound the model's range is in the input's units, the unit, and how the bound follows
    /// from the pipe's scales; the factor from the load to the input. None for MagPipe and for
    /// alpha (the same in both FMUs).
    pub fn limit(&self, name: &str) -> Option<(Limit, f64)> {
        let s = self.physical?;
        let (k, t0) = (s.u_per_v, s.t0);
        let kp = s.p_per_ba.abs();
        let limit = |input, bound, unit, how| Limit { input, bound, unit, how };
        Some(match name {
            "v" => (limit("U", Loads::MAX_V * k, "m/s", "100 U_per_v"), k),
            "dv/dtau" => (limit("dU/dt", Loads::MAX_RATE * k / t0, "m/s^2", "1e6 U_per_v / T0"), k / t0),
            "P" => (limit("Ba", Loads::MAX_P / kp, "T", "1e4 / P_per_Ba"), 1.0 / s.p_per_ba),
            "dP/dtau" => (limit("dBa/dt", Loads::MAX_RATE / (t0 * kp), "T/s", "1e6 / (T0 P_per_Ba)"), 1.0 / (t0 * s.p_per_ba)),
            "dalpha/dtau" => (limit("dalpha/dt", Loads::MAX_RATE / t0, "rad/s", "1e6 / T0"), 1.0 / t0),
            _ => return None,
        })
    }

    /// A load the model refused ([`Loads::validate`]), in this FMU's names: for MagPipePhysical
    /// the input, its value and the bound the model accepts, in the input's units.
    pub fn param_error(&self, e: &ParamError) -> String {
        let (name, value) = match e {
            ParamError::OutOfRange { name, value, .. } | ParamError::NotFinite { name, value } => (*name, *value),
            ParamError::Segment { .. } => return e.to_string(),
        };
        let Some((l, factor)) = self.limit(name) else { return e.to_string() };
        let x = value * factor;
        if x.is_finite() {
            format!("{} = {} {} is beyond {}", l.input, Num(six(x)), l.unit, l.text())
        } else {
            format!("{} = {} is not a finite number", l.input, Num(x))
        }
    }

    pub fn model_error(&self, e: &ModelError) -> String {
        match e {
            ModelError::Param(p) => self.param_error(p),
            _ => e.to_string(),
        }
    }

    pub fn statics_error(&self, e: &StaticsError) -> String {
        if self.physical.is_none() {
            return e.to_string();
        }
        match e {
            StaticsError::Model(m) => self.model_error(m),
            StaticsError::NoConvergence { v, p, alpha, residual, iterations } => format!(
                "Newton's method did not converge for {}: residual {residual:.3e} after {iterations} iterations",
                self.loads(*v, *p, *alpha)
            ),
            StaticsError::ContinuationStalled { v, p, reached } => {
                format!(
                    "continuation from the straight pipe stalled at {reached:.4} of the way to {}, {}",
                    self.flow(*v),
                    self.magnetic(*p)
                )
            }
        }
    }

    pub fn stability_error(&self, e: &StabilityError) -> String {
        match e {
            StabilityError::Model(m) => self.model_error(m),
            StabilityError::Statics(s) => self.statics_error(s),
            StabilityError::EigenNoConvergence => e.to_string(),
        }
    }

    /// `parameter = at` of a continuation (`v`, `P` or `alpha`) in this FMU's names.
    fn at(&self, parameter: &str, at: f64) -> String {
        match parameter {
            "v" => self.flow(at),
            "P" => self.magnetic(at),
            _ => format!("{parameter} = {at}"),
        }
    }

    pub fn branch_error(&self, e: &BranchError) -> String {
        if self.physical.is_none() {
            return e.to_string();
        }
        let input = |parameter: &str| {
            match parameter {
                "v" => "U",
                "P" => "Ba",
                other => other,
            }
            .to_string()
        };
        match e {
            BranchError::Model(m) => self.model_error(m),
            BranchError::Statics(s) => self.statics_error(s),
            BranchError::Stability(s) => self.stability_error(s),
            BranchError::Stalled { parameter, at } => {
                format!("continuation in {} stalled at {}", input(parameter), self.at(parameter, *at))
            }
            BranchError::Settle { parameter, at, reason } => {
                format!("the dynamics of a jump at {} failed: {reason}", self.at(parameter, *at))
            }
            BranchError::NoEquilibrium { v, p, alpha } => format!(
                "no static equilibrium at {}: the unstable branch past critical_flow_speed ends at a fold and the branch search finds none",
                self.loads(*v, *p, *alpha)
            ),
            BranchError::SearchUnverified { p } => {
                let per_ba = self.physical.map_or(1.0, |s| s.p_per_ba.abs());
                format!(
                    "the branch search is verified to find every stable equilibrium only for |Ba| <= {} T of this pipe ({SEARCH_VERIFIED_P} / P_per_Ba; {})",
                    Num(six(SEARCH_VERIFIED_P / per_ba)),
                    self.magnetic(*p)
                )
            }
        }
    }

    pub fn sensitivity_error(&self, e: &SensitivityError) -> String {
        let Some(s) = self.physical else { return e.to_string() };
        let not = "critical_flow_speed is not differentiable here";
        match e {
            SensitivityError::Model(m) => self.model_error(m),
            SensitivityError::Statics(x) => self.statics_error(x),
            SensitivityError::Stability(x) => self.stability_error(x),
            SensitivityError::Branch(x) => self.branch_error(x),
            SensitivityError::FlutterWithoutReport => format!("{not}: a flutter loss without its report"),
            SensitivityError::LossOffSingularPoint { v_cr, smallest, largest } => format!(
                "{not}: the loss at {} is not at a located singular point of K_q (smallest singular value {smallest:.2e} of {largest:.2e})",
                self.flow(*v_cr)
            ),
            SensitivityError::BranchPointLoss { v_cr, slope } => format!(
                "{not}: the loss at {} is at a branch point (psi^T dK/dU = {:.2e} s/m), where critical_flow_speed has no derivative in general",
                self.flow(*v_cr),
                slope / s.u_per_v
            ),
            SensitivityError::HopfRefinement { v, re } => {
                format!("the Hopf point near {} could not be refined (Re lambda = {re:.3e} per tau)", self.flow(*v))
            }
            SensitivityError::NoSuchParameter { .. } | SensitivityError::SingularEquilibrium | SensitivityError::DefectiveEigenvalue { .. } => {
                e.to_string()
            }
        }
    }

    pub fn sim_error(&self, e: &SimError) -> String {
        match e {
            SimError::Model(m) => self.model_error(m),
            SimError::Statics(s) => self.statics_error(s),
            SimError::Stability(s) => self.stability_error(s),
            SimError::Branch(b) => self.branch_error(b),
            SimError::Sensitivity(s) => self.sensitivity_error(s),
            SimError::Solver(_) | SimError::InvalidState(_) | SimError::WorkLimit { .. } => e.to_string(),
        }
    }

    pub fn analysis_error(&self, e: &AnalysisError) -> String {
        match e {
            AnalysisError::Model(m) => self.model_error(m),
            AnalysisError::Branch(b) => self.branch_error(b),
            AnalysisError::Sensitivity(s) => self.sensitivity_error(s),
        }
    }

    /// A failed call's message: the error's Display, with the reason of a failed
    /// initialisation or step in this FMU's names.
    pub fn fmu_error(&self, e: &FmuError) -> String {
        if self.physical.is_none() {
            return e.to_string();
        }
        match e {
            FmuError::Initialisation(source) => format!("initialisation failed: {}", self.sim_error(source)),
            FmuError::StepFailed { time, tau, h, source } => format!(
                "the step from t = {time} s (tau = {tau}) over {h} s failed: {}{}; the FMU stays at t = {time} s and asks to terminate",
                self.sim_error(source),
                super::error::step_hint(source)
            ),
            _ => e.to_string(),
        }
    }
}
