//! Warnings for results the FMU computes but cannot vouch for, each checked where the values
//! are used and with the values in use, so the order in which an importer set them never
//! matters: at `fmi2ExitInitializationMode` (the final parameters and the start inputs) and at
//! each step (the inputs the step starts from: `fmi2DoStep`, Model Exchange's
//! `fmi2CompletedIntegratorStep`). A set call only refuses values the model cannot use
//! (src/fmu/validation.rs); it never warns.
//!
//! - inputs outside the validated ranges (v outside the bounds of `v`, |P| above
//!   [`VALIDATED_P`]), once per excursion;
//! - plausibility hints with the numbers: an angle that looks like degrees ([`degrees_hint`]),
//!   a field that looks like millitesla ([`millitesla_hint`]), and for MagPipePhysical a pipe
//!   too short or thick for the slender-beam model ([`MIN_SLENDERNESS`]);
//! - a `target_accuracy` that the largest N cannot meet (found by `Instance::choose_modes`).

use super::error::Outcome;
use super::instance::Instance;
use super::logging::{Category, Level};
use super::physical::six;
use super::variables::RealInput;
use crate::model::params::Num;

/// The largest |P| over which the model and its numerics were verified (the paper's P <= 15;
/// the branch rule, the critical-velocity path, the quadrature, the error estimates and the
/// analysis trackers up to P = 100: tests/physics_strong_fields.rs, tests/analysis_tracking.rs;
/// docs/fmu.md, "Validated ranges"). `stable_equilibria` has a range of its own
/// ([`crate::model::branches::SEARCH_VERIFIED_P`]). The validated range of v is the min and max
/// of `v` in the variable list.
pub const VALIDATED_P: f64 = 100.0;

/// The validated range of v: the bounds of MagPipe's input `v`.
pub fn validated_flow() -> (f64, f64) {
    let (lo, hi) = RealInput::V.bounds();
    (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY))
}

/// From this |Ba| (tesla) on, a field is more likely millitesla typed as tesla than meant: the
/// validated |P| <= 100 is |Ba| <= 0.41 T for the default pipe, and lab coils give tens of mT.
pub const MILLITESLA_FROM: f64 = 1.0;

/// The smallest length over outer diameter for which the slender (Euler-Bernoulli) beam of the
/// model describes a pipe; shorter or thicker pipes shear and their sections deform.
pub const MIN_SLENDERNESS: f64 = 10.0;

/// What a message on `Ba` adds where the value looks like millitesla (|Ba| >= [`MILLITESLA_FROM`]):
/// ` (Ba is in tesla: 10 mT would be Ba = 0.01)`; nothing otherwise.
pub fn millitesla_hint(ba: f64) -> String {
    if ba.abs() >= MILLITESLA_FROM {
        format!(" (Ba is in tesla: {} mT would be Ba = {})", Num(ba), Num(ba * 1e-3))
    } else {
        String::new()
    }
}

/// The warning for an angle `alpha` beyond +-2 pi, which looks like degrees:
/// `alpha = 45 rad is more than 2 pi: did you mean degrees? (45 degrees = 0.785 rad)`.
pub fn degrees_hint(alpha: f64) -> Option<String> {
    let turn = 2.0 * std::f64::consts::PI;
    let beyond = if alpha > turn {
        "more than 2 pi"
    } else if alpha < -turn {
        "less than -2 pi"
    } else {
        return None;
    };
    Some(format!("alpha = {} rad is {beyond}: did you mean degrees? ({} degrees = {:.3} rad)", Num(alpha), Num(alpha), alpha.to_radians()))
}

impl Instance {
    /// `fmi2ExitInitializationMode`, once the simulation is built: the inputs and the pipe with
    /// the final values, the target accuracy, and the start in the unstable equilibrium that
    /// `initial_state = 1` was asked for (an informational line, logSolver).
    pub(super) fn check_at_initialisation(&mut self) -> Outcome {
        let units = self.units();
        if let Some(l) = self.initial_unstable {
            let (critical, _) = units.critical_names();
            let flow = if units.physical.is_some() { "U" } else { "v" };
            self.log(Level::Ok, Category::Solver, || {
                format!(
                    "initial_state = 1: no stable static equilibrium is left at {} ({critical} is below {flow}); the pipe starts at rest in the unstable one",
                    units.of(&l)
                )
            });
        }
        if let Some(s) = units.physical {
            // The validated ranges of this pipe, in its units.
            let (v_min, v_max) = validated_flow();
            self.log(Level::Ok, Category::Solver, || {
                format!(
                    "this pipe: U_per_v = {} m/s, P_per_Ba = {} per tesla, T0 = {} s; the model is validated for U in [{}, {}] m/s and |Ba| <= {} T (the results outside are computed but not verified)",
                    Num(six(s.u_per_v)),
                    Num(six(s.p_per_ba)),
                    Num(six(s.t0)),
                    Num(six(v_min * s.u_per_v)),
                    Num(six(v_max * s.u_per_v)),
                    Num(six(VALIDATED_P / s.p_per_ba.abs()))
                )
            });
        }
        let mut outcome = self.check_inputs_in_use();
        if let Some(message) = self.slenderness_warning() {
            self.warn(&message);
            outcome = Outcome::Warning;
        }
        if let Some(message) = self.accuracy_unmet.take() {
            self.warn(&message);
            outcome = Outcome::Warning;
        }
        outcome
    }

    /// The inputs a step uses (and those of initialisation): fmi2Warning and a message, once
    /// per excursion, when v or the magnetic load P leave the range in which the model and its
    /// numerics were verified (the bounds of `v`, [`VALIDATED_P`]) but stay meaningful (their
    /// refusal bounds are `Loads::validate`'s), and when alpha looks like degrees.
    /// MagPipePhysical says it of U and Ba, with the ranges of its pipe in m/s and T.
    pub(super) fn check_inputs_in_use(&mut self) -> Outcome {
        let (v, ba, alpha) = (self.inputs.v, self.inputs.ba, self.inputs.alpha);
        let p = self.params.p_per_ba * ba;
        let (v_min, v_max) = validated_flow();
        let units = self.units();
        let mut outcome = Outcome::Ok;
        let v_out = !(v_min..=v_max).contains(&v);
        if v_out && !self.warned.range.0 {
            let message = match (self.physical, units.physical) {
                // MagPipePhysical names its input U, and the range of U for this pipe.
                (Some(side), Some(s)) => {
                    let why = if v < 0.0 { " (a negative U is an aspirating pipe, which the model has not been checked for)" } else { "" };
                    format!(
                        "U = {} m/s is outside the validated range [{}, {}] m/s of this pipe ({v_min} to {v_max} U_per_v, U_per_v = {} m/s){why}",
                        Num(side.u),
                        Num(six(v_min * s.u_per_v)),
                        Num(six(v_max * s.u_per_v)),
                        Num(six(s.u_per_v))
                    )
                }
                _ => {
                    let why = if v < 0.0 { " (a negative v is an aspirating pipe, which the model has not been checked for)" } else { "" };
                    format!("v = {} is outside the validated range [{v_min}, {v_max}]{why}", Num(v))
                }
            };
            self.warn(&format!("{message}; the results are computed but not verified there"));
            outcome = Outcome::Warning;
        }
        let p_out = p.abs() > VALIDATED_P;
        if p_out && !self.warned.range.1 {
            let message = match units.physical {
                Some(s) => format!(
                    "Ba = {} T is outside the validated |Ba| <= {} T of this pipe ({VALIDATED_P} / P_per_Ba, P_per_Ba = {} per tesla)",
                    Num(ba),
                    Num(six(VALIDATED_P / s.p_per_ba.abs())),
                    Num(six(s.p_per_ba))
                ),
                None => format!(
                    "Ba = {} T gives the magnetic load P = {}, outside the validated |P| <= {VALIDATED_P} (|Ba| <= {} T for P_per_Ba = {})",
                    Num(ba),
                    Num(p),
                    Num(VALIDATED_P / self.params.p_per_ba.abs()),
                    Num(self.params.p_per_ba)
                ),
            };
            self.warn(&format!("{message}; the results are computed but not verified there{}", millitesla_hint(ba)));
            outcome = Outcome::Warning;
        }
        let degrees = degrees_hint(alpha);
        if let (Some(message), false) = (&degrees, self.warned.degrees) {
            self.warn(message);
            outcome = Outcome::Warning;
        }
        self.warned.range = (v_out, p_out);
        self.warned.degrees = degrees.is_some();
        outcome
    }

    /// MagPipePhysical: a pipe shorter than [`MIN_SLENDERNESS`] outer diameters, with the numbers
    /// (and the unit where the diameter looks like millimetres typed as metres).
    fn slenderness_warning(&self) -> Option<String> {
        let pipe = &self.physical?.pipe;
        let (length, outer) = (pipe.length, pipe.outer_diameter);
        let ratio = length / outer;
        if ratio >= MIN_SLENDERNESS {
            return None;
        }
        let mm = if outer >= 1.0 {
            format!(" (the diameters are in metres: {} mm would be outer_diameter = {})", Num(outer), Num(outer * 1e-3))
        } else {
            String::new()
        };
        Some(format!(
            "L / outer_diameter = {} / {} = {} is below {MIN_SLENDERNESS}: the slender-beam model is not valid for so short or thick a pipe; the results are computed but not verified{mm}",
            Num(length),
            Num(outer),
            Num(four_digits(ratio))
        ))
    }
}

/// `x` to four significant digits, for a message.
fn four_digits(x: f64) -> f64 {
    format!("{x:.3e}").parse().unwrap_or(x)
}
