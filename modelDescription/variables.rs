//! The one list of MagPipe's variables: name, value reference, type, causality, unit, range,
//! start value and description. Everything else follows from it: build.rs checks it and emits
//! the FMI 2.0 model description (from the template `modelDescription/fmi2.xml`, see
//! `modelDescription/fmi2.rs`) and the typed Rust side (`src/fmu/variables.rs`: one enum of the
//! variables of each type and causality, the `Parameters` and `Inputs` structs, their accessors
//! and ranges). `cargo xtask fmu` ships the same emitted XML.
//!
//! Adding a parameter is one entry here plus the code that uses its field. Plain data only: this
//! file is compiled into build.rs, xtask and the library alike.

/// The variable's type and its type-specific attributes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A Real: `unit` (declared in the template's UnitDefinitions), optional display unit and quantity.
    Real {
        unit: &'static str,
        display_unit: Option<&'static str>,
        quantity: Option<&'static str>,
    },
    Integer,
    Boolean,
    /// An Enumeration of a SimpleType of the template's TypeDefinitions (FMI 2.0 reads it as an Integer).
    Enumeration {
        declared_type: &'static str,
    },
}

/// FMI causality (with the variability and initial that go with it here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Continuous input, start value required.
    Input,
    /// Fixed parameter (`initial="exact"`), set before initialisation.
    Parameter,
    /// Output computed from the state and inputs (`initial="calculated"`); `discrete` for Integers.
    Output,
    /// Fixed parameter computed from the other parameters (`initial="calculated"`, no start):
    /// MagPipePhysical's dimensionless groups and scales, readable from initialisation on.
    CalculatedParameter,
}

/// What an output depends on (ModelStructure/Outputs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dependencies {
    /// Not an output.
    None,
    /// The shape only: the states q.
    Shape,
    /// The field inputs Ba and alpha (analyses of the equilibrium at the current field).
    Field,
    /// All three inputs.
    Inputs,
    /// Nothing that changes after initialisation.
    Constant,
    /// The flow input only (MagPipePhysical's v from U).
    Flow,
}

/// One variable, or an array of `count` scalars `name[0]`..`name[count-1]` with consecutive
/// value references from `vr` (FMI 2.0 lists them as scalars).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// The name in the model description.
    pub name: &'static str,
    /// The Rust name: field of `Parameters` / `Inputs`, and (in CamelCase) the enum variant.
    pub field: &'static str,
    pub vr: u32,
    pub kind: Kind,
    pub causality: Causality,
    /// Start value as written in the XML (`@MODES` = N of the build); None for outputs.
    pub start: Option<&'static str>,
    /// Inclusive bounds as written in the XML. For parameters they are enforced (fmi2Error
    /// outside); for inputs they are the validated range (fmi2Warning outside, from the call that
    /// uses them; the model's own validation refuses meaningless values).
    pub min: Option<&'static str>,
    pub max: Option<&'static str>,
    pub dependencies: Dependencies,
    /// 1 for a scalar; the number of elements of an array (outputs and parameters).
    pub count: usize,
    /// The index of an array's first element in its name: `name[first_index]`.
    pub first_index: usize,
    /// For arrays, `{k}` is replaced by the index in the name and `{last}` by the last one.
    pub description: &'static str,
}

const DIMENSIONLESS: Kind = Kind::Real { unit: "1", display_unit: None, quantity: None };
const LENGTH: Kind = Kind::Real { unit: "m", display_unit: Some("mm"), quantity: Some("Length") };
const ANGLE: Kind = Kind::Real { unit: "rad", display_unit: Some("deg"), quantity: Some("Angle") };
const TIME: Kind = Kind::Real { unit: "s", display_unit: None, quantity: Some("Time") };
const PER_TESLA: Kind = Kind::Real { unit: "1/T", display_unit: None, quantity: None };
const VELOCITY: Kind = Kind::Real { unit: "m/s", display_unit: None, quantity: Some("Velocity") };
const PRESSURE: Kind = Kind::Real { unit: "Pa", display_unit: Some("MPa"), quantity: Some("Pressure") };
const DENSITY: Kind = Kind::Real { unit: "kg/m3", display_unit: None, quantity: Some("Density") };
const ACCELERATION: Kind = Kind::Real { unit: "m/s2", display_unit: None, quantity: Some("Acceleration") };
const FLUX_DENSITY: Kind = Kind::Real { unit: "T", display_unit: Some("mT"), quantity: Some("MagneticFluxDensity") };

const fn input(
    name: &'static str,
    field: &'static str,
    vr: u32,
    kind: Kind,
    start: &'static str,
    range: (&'static str, &'static str),
    description: &'static str,
) -> Variable {
    Variable {
        name,
        field,
        vr,
        kind,
        causality: Causality::Input,
        start: Some(start),
        min: Some(range.0),
        max: Some(range.1),
        dependencies: Dependencies::None,
        count: 1,
        first_index: 0,
        description,
    }
}

const fn parameter(
    name: &'static str,
    field: &'static str,
    vr: u32,
    kind: Kind,
    start: &'static str,
    range: (Option<&'static str>, Option<&'static str>),
    description: &'static str,
) -> Variable {
    parameter_array(name, field, vr, kind, start, range, 1, 0, description)
}

/// An array of `count` parameters `name[first_index]`.. with one start value and one range.
#[allow(clippy::too_many_arguments)]
const fn parameter_array(
    name: &'static str,
    field: &'static str,
    vr: u32,
    kind: Kind,
    start: &'static str,
    range: (Option<&'static str>, Option<&'static str>),
    count: usize,
    first_index: usize,
    description: &'static str,
) -> Variable {
    Variable {
        name,
        field,
        vr,
        kind,
        causality: Causality::Parameter,
        start: Some(start),
        min: range.0,
        max: range.1,
        dependencies: Dependencies::None,
        count,
        first_index,
        description,
    }
}

const fn output(
    name: &'static str,
    field: &'static str,
    vr: u32,
    kind: Kind,
    dependencies: Dependencies,
    count: usize,
    description: &'static str,
) -> Variable {
    Variable {
        name,
        field,
        vr,
        kind,
        causality: Causality::Output,
        start: None,
        min: None,
        max: None,
        dependencies,
        count,
        first_index: 0,
        description,
    }
}

/// Number of centreline points of `shape_x[k]`, `shape_y[k]`.
pub const SHAPE_POINTS: usize = 21;

/// Every variable, in the order of ModelVariables (the continuous states of Model Exchange
/// follow them; see `modelDescription/fmi2.rs`).
pub const VARIABLES: &[Variable] = &[
    input("v", "v", 0, Kind::Real { unit: "1", display_unit: None, quantity: Some("DimensionlessFlowVelocity") }, "0", ("0", "20"),
        "Dimensionless flow velocity v = sqrt(M/EI) U L (U in m/s = v / (L sqrt(M/EI))); a jump between steps applies the flow impulse (see flow_impulse), fmi2SetRealInputDerivatives gives a ramp inside the step"),
    input("Ba", "ba", 1, FLUX_DENSITY, "0", ("-0.41432", "0.41432"),
        "Magnitude of the applied uniform magnetic field B^a; the dimensionless magnetic load is P = P_per_Ba * Ba"),
    input("alpha", "alpha", 2, ANGLE, "0", ("-1000", "1000"),
        "Angle between the applied field and the undeformed pipe axis x0 (gravity points along +x0)"),
    parameter("beta", "beta", 10, DIMENSIONLESS, "0.142", (Some("0"), Some("1")),
        "Mass ratio beta = M/(m+M) of fluid to pipe plus fluid (paper's value)"),
    parameter("gamma", "gamma", 11, DIMENSIONLESS, "18.9", (Some("-10000"), Some("10000")),
        "Gravity group gamma = (m+M) L^3 g / EI (paper's value)"),
    parameter("mu", "mu", 12, DIMENSIONLESS, "0.005", (Some("0"), Some("10")),
        "Kelvin-Voigt damping group mu = sqrt(EI/(m+M)) a / L^2 (paper's value)"),
    parameter("S", "segments", 20, Kind::Integer, "1", (Some("1"), Some("64")),
        "Number of equal segments with alternating magnetisation (the paper's; used when magnetisation_segments = 0)"),
    parameter("N", "modes", 21, Kind::Integer, "@MODES", (Some("1"), Some("32")),
        "Number of Galerkin modes (structural: fixes the size of the state; set before initialisation)"),
    parameter("P_per_Ba", "p_per_ba", 13, PER_TESLA, "241.358611401", (None, None),
        "Magnetic load per tesla of applied field, A L^2 B^r / (EI mu_0); default from the elastomer pipe carrying water with B^r = 0.1 T (docs/fmu.md)"),
    parameter("T0", "t0", 14, TIME, "0.951601166276", (Some("1e-9"), None),
        "Time scale T0 = L^2 sqrt((m+M)/EI): FMU time t = T0 tau; default from the elastomer pipe carrying water (docs/fmu.md)"),
    parameter("L", "length", 15, LENGTH, "0.47", (Some("0"), None),
        "Pipe length (scales tip_x, tip_y, shape_x, shape_y to metres)"),
    parameter("model", "model", 22, Kind::Enumeration { declared_type: "ModelRung" }, "0", (None, None),
        "Model ladder: 0 = exact, 1 = cubic Taylor truncation, 2 = linearised about the static equilibrium of the current inputs, 3 = quasistatic (static equilibrium at each communication point; valid below v_cr for slow inputs), 4 = auto (at each step the cheapest of 0, 2, 3 within model_tolerance; see active_model)"),
    parameter("solver", "solver", 23, Kind::Enumeration { declared_type: "Integrator" }, "0", (None, None),
        "Time integrator: 0 = automatic (DOP853, switching once to Radau IIA 5 when its steps are limited by stability), 1 = RK4 with fixed step rk4_step, 2 = DOPRI5, 3 = Radau IIA 5 (implicit), 4 = DOP853; the adaptive ones use relative tolerance 'tolerance'"),
    parameter("tolerance", "tolerance", 16, DIMENSIONLESS, "1e-06", (Some("1e-14"), Some("1")),
        "Relative tolerance of the adaptive integrator (absolute tolerance = tolerance / 100); a tolerance given to fmi2SetupExperiment overrides it"),
    parameter("rk4_step", "rk4_step", 17, DIMENSIONLESS, "0.01", (Some("0"), None),
        "Largest RK4 step in units of tau (solver = 1)"),
    parameter("nodes_per_panel", "nodes_per_panel", 24, Kind::Integer, "0", (Some("0"), Some("64")),
        "Gauss-Legendre nodes per quadrature panel; 0 = the measured default for N"),
    parameter("initial_state", "initial_state", 25, Kind::Enumeration { declared_type: "InitialState" }, "0", (None, None),
        "Initial condition: 0 = straight pipe at rest, 1 = at rest in the equilibrium of the start inputs by the branch rule (where no stable one is left, the unstable one, said in logSolver)"),
    parameter("initial_perturbation", "initial_perturbation", 18, DIMENSIONLESS, "0", (Some("-10"), Some("10")),
        "Added to the first generalised coordinate q1 at initialisation (lets flutter start from an unstable equilibrium)"),
    parameter("flow_impulse", "flow_impulse", 30, Kind::Boolean, "true", (None, None),
        "If true, a jump of v between communication steps applies the exact momentum change M dp = -sqrt(beta) dv g(q); if false, v jumps without impulse"),
    output("zeta1", "zeta1", 100, DIMENSIONLESS, Dependencies::Shape, 1,
        "Longitudinal tip displacement, dimensionless: zeta1 = Int_0^1 cos(theta) dxi - 1"),
    output("eta1", "eta1", 101, DIMENSIONLESS, Dependencies::Shape, 1,
        "Transverse tip displacement, dimensionless: eta1 = Int_0^1 sin(theta) dxi"),
    output("theta1", "theta1", 102, ANGLE, Dependencies::Shape, 1, "Tip rotation theta(1)"),
    output("tip_x", "tip_x", 103, LENGTH, Dependencies::Shape, 1, "Tip position along x0: L (1 + zeta1)"),
    output("tip_y", "tip_y", 104, LENGTH, Dependencies::Shape, 1, "Tip position across the axis: L eta1"),
    output("critical_velocity", "critical_velocity", 105, Kind::Real { unit: "1", display_unit: None, quantity: Some("DimensionlessFlowVelocity") }, Dependencies::Field, 1,
        "Critical flow velocity v_cr (dimensionless) at the current Ba and alpha: loss of stability of the static equilibrium; 30 (the end of the scan) if stable up to v = 30"),
    output("stability_margin", "stability_margin", 106, Kind::Real { unit: "1/s", display_unit: None, quantity: Some("GrowthRate") }, Dependencies::Inputs, 1,
        "Largest real part of the eigenvalues, in 1/s, of the linearisation about the equilibrium of the current inputs (the branch rule); positive means that equilibrium is unstable, -1/margin is the slowest decay time of small motions about it"),
    output("shape_x", "shape_x", 200, LENGTH, Dependencies::Shape, SHAPE_POINTS,
        "Centreline x0 coordinate at xi = {k}/{last}: L Int_0^xi cos(theta)"),
    output("shape_y", "shape_y", 300, LENGTH, Dependencies::Shape, SHAPE_POINTS,
        "Centreline transverse coordinate at xi = {k}/{last}: L Int_0^xi sin(theta)"),
    parameter("coil_time_constant", "coil_time_constant", 19, Kind::Real { unit: "s", display_unit: Some("ms"), quantity: Some("Time") }, "0", (Some("0"), None),
        "Coil time constant: the applied field (Ba, alpha) follows its command as an exact first-order lag with this time constant; 0 = no lag (the field jumps with the command). Co-simulation only (Model Exchange requires 0)"),
    parameter("max_rhs_per_step", "max_rhs_per_step", 26, Kind::Integer, "0", (Some("0"), None),
        "Work limit of one fmi2DoStep: at most this many right-hand-side evaluations (an analytic Jacobian counts as 20); beyond it the step returns fmi2Discard with a message. 0 = automatic: 5e7 / (N x quadrature nodes), a few seconds per step at every N"),
    parameter("buckling_side", "buckling_side", 27, Kind::Integer, "1", (Some("-1"), Some("1")),
        "Side taken at a symmetric branch point of the static equilibria where both sides are stable (e.g. S = 1, alpha = pi past P = 7.45): +1 the side with eta1 > 0, -1 the side with eta1 < 0 (0 is refused)"),
    output("instability", "instability", 107, Kind::Integer, Dependencies::Field, 1,
        "How the equilibrium of the current Ba and alpha loses stability at critical_velocity as v rises: 0 stable up to v = 30, 1 flutter (Hopf), 2 divergence or fold with no stable equilibrium to go to"),
    output("stable_equilibria", "stable_equilibria", 108, Kind::Integer, Dependencies::Inputs, 1,
        "Number of stable static equilibria the branch search finds at the current inputs; 2 or more: bistable, the pipe can snap between them"),
    parameter("target_accuracy", "target_accuracy", 28, DIMENSIONLESS, "0", (Some("0"), Some("0.1")),
        "Co-simulation: at initialisation the smallest N whose estimated relative error of critical_velocity and of the static tip position (relative to L) is below this, at the start inputs (replaces N; see modes_used); 0 = off, N as set. Model Exchange keeps the N of its build and warns if it misses the target"),
    output("critical_velocity_error", "critical_velocity_error", 109, Kind::Real { unit: "1", display_unit: None, quantity: Some("DimensionlessFlowVelocity") }, Dependencies::Field, 1,
        "Estimated discretisation error of critical_velocity at the N in use: |v_cr(N) - v_cr(2N + 2)| / (1 - (N/(2N + 2))^3.1) (docs/accuracy.md)"),
    output("tip_error", "tip_error", 110, LENGTH, Dependencies::Inputs, 1,
        "Estimated discretisation error of the static tip position at the current inputs, L |tip(N) - tip(2N + 2)| / (1 - (N/(2N + 2))^2.8)"),
    output("modes_used", "modes_used", 111, Kind::Integer, Dependencies::Constant, 1,
        "The number of Galerkin modes N in use (N, or the one target_accuracy chose)"),
    output("dvcr_dBa", "dvcr_dba", 112, Kind::Real { unit: "1/T", display_unit: None, quantity: None }, Dependencies::Field, 1,
        "Derivative of critical_velocity with respect to Ba (P_per_Ba dv_cr/dP) along the branch rule, by implicit differentiation at the crossing (flutter: eigenvalue derivatives; fold: null vectors of K_q); 0 where critical_velocity is constant nearby (stable up to v = 30, or lost at rest) or has no derivative (a loss at a branch point; logged)"),
    output("dvcr_dalpha", "dvcr_dalpha", 113, Kind::Real { unit: "1/rad", display_unit: None, quantity: None }, Dependencies::Field, 1,
        "Derivative of critical_velocity with respect to alpha along the branch rule, as dvcr_dBa; 0 where that is"),
    parameter("magnetisation_segments", "magnetisation_segments", 29, Kind::Integer, "0", (Some("0"), Some("16")),
        "Number of segments of a general piecewise-constant magnetisation, given by segment_end[k], magnetisation[k] and magnetisation_angle[k] for k = 1..magnetisation_segments (the rest are ignored); 0 = the S equal alternating segments of the paper (S is ignored otherwise)"),
    parameter_array("segment_end", "segment_end", 400, DIMENSIONLESS, "1", (Some("0"), Some("1")), 16, 1,
        "End xi of magnetisation segment {k} as a fraction of L (the segment starts at the previous end, 0 for k = 1); the ends must increase, each at least 1e-6 past the previous, and the last (k = magnetisation_segments) must be 1"),
    parameter_array("magnetisation", "magnetisation", 420, DIMENSIONLESS, "1", (Some("-10"), Some("10")), 16, 1,
        "Signed strength of the magnetisation of segment {k}, relative to the remanence B^r in P_per_Ba (1 = the paper's; 0 = unmagnetised)"),
    parameter_array("magnetisation_angle", "magnetisation_angle", 440, ANGLE, "0", (Some("-1000"), Some("1000")), 16, 1,
        "Direction of the magnetisation of segment {k} from the pipe's tangent, counted as theta (0 = along the tangent, as in the paper)"),
    parameter("model_tolerance", "model_tolerance", 31, DIMENSIONLESS, "0.001", (Some("1e-09"), Some("0.1")),
        "model = 4 (auto): the tip error, relative to L, that a reduced rung (quasistatic or linear) may add to the exact model's trace; a rung is entered within half of it and left beyond it (docs/model_auto.md)"),
    output("active_model", "active_model", 120, Kind::Integer, Dependencies::Inputs, 1,
        "The rung that made the last step: model, or for model = 4 (auto) the one it chose: 0 exact, 2 linear, 3 quasistatic"),
];

/// Which FMU a model description is for; one library serves both (and FMI 2.0 and 3.0 alike).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    /// MagPipe.fmu: the dimensionless groups as parameters, the dimensionless flow velocity v.
    Regular,
    /// MagPipePhysical.fmu: a physical pipe in SI units ([`physical_variables`]).
    Physical,
}

impl Variant {
    /// Both variants.
    pub const ALL: [Variant; 2] = [Variant::Regular, Variant::Physical];

    /// The variables of this FMU, in the order of ModelVariables.
    pub fn variables(self) -> Vec<Variable> {
        match self {
            Variant::Regular => VARIABLES.to_vec(),
            Variant::Physical => physical_variables(),
        }
    }

    /// The FMI 2.0 modelIdentifier (the library's name in the FMU).
    pub fn model_identifier(self) -> &'static str {
        match self {
            Variant::Regular => "MagPipe",
            Variant::Physical => "MagPipePhysical",
        }
    }

    /// The loads of the acceleration in the states' descriptions, in this FMU's variables.
    pub fn loads(self) -> &'static str {
        match self {
            Variant::Regular => "v, P, alpha",
            Variant::Physical => "v, P_per_Ba Ba, alpha",
        }
    }

    /// The FMI 3.0 modelIdentifier.
    pub fn model_identifier_fmi3(self) -> &'static str {
        match self {
            Variant::Regular => "MagPipe3",
            Variant::Physical => "MagPipePhysical3",
        }
    }
}

/// A calculated parameter of MagPipePhysical: no start, no bounds (the pipe's properties have them).
const fn calculated(name: &'static str, field: &'static str, vr: u32, kind: Kind, description: &'static str) -> Variable {
    Variable { causality: Causality::CalculatedParameter, start: None, ..parameter(name, field, vr, kind, "0", (None, None), description) }
}

/// The flow speed input of MagPipePhysical (validated up to v = 20 through the pipe's scale, so no max here).
const FLOW_SPEED: Variable = Variable {
    min: Some("0"),
    max: None,
    ..input("U", "u", 3, VELOCITY, "0", ("0", "0"),
        "Mean flow speed U of the fluid (m/s); the model's v = U L sqrt(M/EI) = U / U_per_v (paper eq. 20). Validated up to 20 U_per_v (26.2 m/s for the default pipe; fmi2Warning beyond, with the range of this pipe in m/s); a jump between steps applies the flow impulse (see flow_impulse), fmi2SetRealInputDerivatives gives a ramp inside the step")
};

/// MagPipePhysical's dimensionless flow velocity, an output at MagPipe's value reference of v.
const FLOW_VELOCITY: Variable = output(
    "v",
    "v",
    0,
    Kind::Real { unit: "1", display_unit: None, quantity: Some("DimensionlessFlowVelocity") },
    Dependencies::Flow,
    1,
    "Dimensionless flow velocity v = U L sqrt(M/EI) = U / U_per_v (eq. 20), calculated from U: the flow the model computes with",
);

/// The variables of MagPipePhysical.fmu: [`VARIABLES`] with the rows whose `field` is named here
/// replaced, in place, by the rows beside it (docs/fmu.md, "MagPipePhysical.fmu"): the flow speed
/// U for the input v (v becomes an output calculated from U), the pipe's properties after L (the groups follow from them by paper eq. 20, 35, 36:
/// `PhysicalPipe::derive` in src/model/params.rs), the groups and scales as calculated
/// parameters at the value references of MagPipe's parameters (with U_per_v after T0), and the critical flow speed in
/// m/s for the dimensionless critical velocity (and its error estimate and derivatives). Defaults: `PhysicalPipe::ELASTOMER_WATER`.
pub const PHYSICAL_REPLACEMENTS: &[(&str, &[Variable])] = &[
    ("v", &[FLOW_SPEED, FLOW_VELOCITY]),
    ("beta", &[calculated("beta", "beta", 10, DIMENSIONLESS,
        "Mass ratio beta = M/(m+M) of fluid to pipe plus fluid (eq. 20), calculated: m = rho pi (outer_diameter^2 - inner_diameter^2)/4 with rho = (1 - psi) matrix_density + psi particle_density (eq. 36), M = fluid_density pi inner_diameter^2/4")]),
    ("gamma", &[calculated("gamma", "gamma", 11, DIMENSIONLESS,
        "Gravity group gamma = (m+M) L^3 gravity / EI (eq. 20), calculated: E = matrix_youngs_modulus exp(2.5 psi / (1 - 1.35 psi)) (eq. 35), I = pi (outer_diameter^4 - inner_diameter^4)/64")]),
    ("mu", &[calculated("mu", "mu", 12, DIMENSIONLESS,
        "Kelvin-Voigt damping group mu = sqrt(EI/(m+M)) a / L^2 = kelvin_voigt_coefficient / T0 (eq. 20), calculated")]),
    ("p_per_ba", &[calculated("P_per_Ba", "p_per_ba", 13, PER_TESLA,
        "Magnetic load per tesla of applied field, A L^2 composite_remanence / (EI mu_0) (eq. 20), calculated: the model's dimensionless magnetic load is P_per_Ba * Ba")]),
    ("t0", &[
        calculated("T0", "t0", 14, TIME,
            "Time scale T0 = L^2 sqrt((m+M)/EI), calculated: FMU time t = T0 tau"),
        calculated("U_per_v", "u_per_v", 510, VELOCITY,
            "Flow speed per unit of the dimensionless flow velocity, U / v = 1 / (L sqrt(M/EI)) (eq. 20), calculated: the scale of U, critical_flow_speed and its error and derivatives"),
    ]),
    ("length", &[
        parameter("L", "length", 15, LENGTH, "0.47", (Some("1e-6"), Some("1e4")),
            "Pipe length L: gamma grows as L^3, T0 and P_per_Ba as L^2, v as L and mu as 1/L^2 (beta does not depend on it); scales tip_x, tip_y, shape_x, shape_y to metres"),
        parameter("outer_diameter", "outer_diameter", 500, LENGTH, "0.0157", (Some("1e-9"), Some("1e3")),
            "Outer diameter Do of the pipe (above inner_diameter, checked at initialisation)"),
        parameter("inner_diameter", "inner_diameter", 501, LENGTH, "0.0063", (Some("1e-9"), Some("1e3")),
            "Inner diameter Di, the bore the fluid flows in (the pipe conveys fluid; below outer_diameter, checked at initialisation)"),
        parameter("matrix_youngs_modulus", "matrix_youngs_modulus", 502, PRESSURE, "3868000", (Some("1"), Some("1e13")),
            "Young's modulus E0 of the pure rubber matrix; the filled rubber's E = E0 exp(2.5 psi / (1 - 1.35 psi)) (eq. 35)"),
        parameter("particle_volume_fraction", "particle_volume_fraction", 503, DIMENSIONLESS, "0.02", (Some("0"), Some("0.7")),
            "Volume fraction psi of the hard-magnetic particles, in [0, 0.7] (eq. 35 has its pole at psi = 1/1.35 = 0.74)"),
        parameter("matrix_density", "matrix_density", 504, DENSITY, "1030.26", (Some("0"), Some("1e5")),
            "Density rho_m of the rubber matrix (> 0); the filled rubber's rho = (1 - psi) rho_m + psi rho_p (eq. 36)"),
        parameter("particle_density", "particle_density", 505, DENSITY, "7500", (Some("0"), Some("1e5")),
            "Density rho_p of the hard-magnetic particles (> 0; eq. 36)"),
        parameter("composite_remanence", "composite_remanence", 506, FLUX_DENSITY, "0.024", (Some("-10"), Some("10")),
            "Remanent magnetic flux density B^r of the magnetised composite (the rubber with its particles), not of the particles alone: the B^r of P_per_Ba = A L^2 B^r / (EI mu_0) (eq. 20). For particles of remanence B_p at volume fraction psi, magnetised to saturation along the pipe, the composite's is psi B_p (the volume average: the default 0.024 T is particle_volume_fraction = 0.02 of NdFeB particles of 1.2 T)"),
        parameter("kelvin_voigt_coefficient", "kelvin_voigt_coefficient", 507, TIME, "0.004758", (Some("0"), Some("1e3")),
            "Kelvin-Voigt coefficient a of the rubber (viscous stress a dE/dt per unit of E); mu = a / T0"),
        parameter("fluid_density", "fluid_density", 508, DENSITY, "1000", (Some("1e-3"), Some("1e5")),
            "Density of the conveyed fluid (the pipe conveys fluid: at least 1e-3 kg/m3, so that the flow speed per unit of v, sqrt(EI/M)/L, stays finite)"),
        parameter("gravity", "gravity", 509, ACCELERATION, "9.81", (Some("-1e3"), Some("1e3")),
            "Gravitational acceleration g along +x0, the undeformed pipe axis (negative: the pipe stands upright); enters gamma"),
    ]),
    ("critical_velocity", &[output("critical_flow_speed", "critical_flow_speed", 114, VELOCITY, Dependencies::Field, 1,
        "Critical flow speed U_cr in m/s at the current Ba and alpha: the U at which the static equilibrium of the branch rule loses stability; 30 U_per_v (the end of the scan) if stable up to U = 30 U_per_v")]),
    ("critical_velocity_error", &[output("critical_flow_speed_error", "critical_flow_speed_error", 115, VELOCITY, Dependencies::Field, 1,
        "Estimated discretisation error of critical_flow_speed at the N in use, in m/s: |U_cr(N) - U_cr(2N + 2)| / (1 - (N/(2N + 2))^3.1) (docs/accuracy.md)")]),
    ("dvcr_dba", &[output("dUcr_dBa", "ducr_dba", 116, Kind::Real { unit: "m/(s.T)", display_unit: None, quantity: None }, Dependencies::Field, 1,
        "Derivative of critical_flow_speed with respect to Ba along the branch rule, in m/s per T, by implicit differentiation at the crossing (docs/sensitivity.md); 0 where critical_flow_speed is constant nearby (stable up to U = 30 U_per_v, or lost at rest) or has no derivative (a loss at a branch point; logged)")]),
    ("dvcr_dalpha", &[output("dUcr_dalpha", "ducr_dalpha", 117, Kind::Real { unit: "m/(s.rad)", display_unit: None, quantity: None }, Dependencies::Field, 1,
        "Derivative of critical_flow_speed with respect to alpha along the branch rule, in m/s per rad, as dUcr_dBa; 0 where that is")]),
];

/// A row MagPipePhysical shares with MagPipe (the same variable, value reference and type) but
/// describes in its own variables and units: U in m/s where MagPipe says v, Ba in T where MagPipe
/// says P, critical_flow_speed where MagPipe says critical_velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DescriptionPatch {
    /// The `field` of the shared row of [`VARIABLES`].
    pub field: &'static str,
    /// The (min, max) in MagPipePhysical where MagPipe's depend on its P_per_Ba: None keeps MagPipe's.
    pub range: Option<(Option<&'static str>, Option<&'static str>)>,
    pub description: &'static str,
}

/// MagPipePhysical's own descriptions of the rows it shares with MagPipe.
pub const PHYSICAL_DESCRIPTIONS: &[DescriptionPatch] = &[
    DescriptionPatch {
        field: "ba",
        // The validated |Ba| is 20 / P_per_Ba of the pipe in use (as U's range), so no bounds here.
        range: Some((None, None)),
        description: "Magnitude of the applied uniform magnetic field B^a (T); the model's dimensionless magnetic load is P_per_Ba * Ba (eq. 20). Validated up to |Ba| = 20 / P_per_Ba (fmi2Warning beyond, with the range of this pipe in T)",
    },
    DescriptionPatch {
        field: "model",
        range: None,
        description: "Model ladder: 0 = exact, 1 = cubic Taylor truncation, 2 = linearised about the static equilibrium of the current inputs, 3 = quasistatic (static equilibrium at each communication point; valid below critical_flow_speed for slow inputs), 4 = auto (at each step the cheapest of 0, 2, 3 within model_tolerance; see active_model)",
    },
    DescriptionPatch {
        field: "flow_impulse",
        range: None,
        description: "If true, a jump of U between communication steps applies the exact momentum change M dp = -sqrt(beta) dv g(q), dv = dU / U_per_v; if false, U jumps without impulse",
    },
    DescriptionPatch {
        field: "buckling_side",
        range: None,
        description: "Side taken at a symmetric branch point of the static equilibria where both sides are stable (e.g. S = 1, alpha = pi past Ba = 7.45 / P_per_Ba): +1 the side with eta1 > 0, -1 the side with eta1 < 0 (0 is refused)",
    },
    DescriptionPatch {
        field: "instability",
        range: None,
        description: "How the equilibrium of the current Ba and alpha loses stability at critical_flow_speed as U rises: 0 stable up to U = 30 U_per_v, 1 flutter (Hopf), 2 divergence or fold with no stable equilibrium to go to",
    },
    DescriptionPatch {
        field: "target_accuracy",
        range: None,
        description: "Co-simulation: at initialisation the smallest N whose estimated relative error of critical_flow_speed and of the static tip position (relative to L) is below this, at the start inputs (replaces N; see modes_used); 0 = off, N as set. Model Exchange keeps the N of its build and warns if it misses the target",
    },
    DescriptionPatch {
        field: "magnetisation",
        range: None,
        description: "Signed strength of the magnetisation of segment {k}, relative to composite_remanence (1 = the paper's; 0 = unmagnetised)",
    },
];

/// MagPipePhysical's variables before [`PHYSICAL_DESCRIPTIONS`]: [`VARIABLES`] with
/// [`PHYSICAL_REPLACEMENTS`] applied (its own rows, those src/fmu/physical.rs maps).
pub fn physical_rows_replaced() -> Vec<Variable> {
    VARIABLES
        .iter()
        .flat_map(|v| match PHYSICAL_REPLACEMENTS.iter().find(|(field, _)| *field == v.field) {
            Some((_, rows)) => rows.to_vec(),
            None => vec![*v],
        })
        .collect()
}

/// MagPipePhysical's variables: [`VARIABLES`] with [`PHYSICAL_REPLACEMENTS`] applied, then the
/// shared rows described by [`PHYSICAL_DESCRIPTIONS`].
pub fn physical_variables() -> Vec<Variable> {
    physical_rows_replaced()
        .into_iter()
        .map(|v| match PHYSICAL_DESCRIPTIONS.iter().find(|p| p.field == v.field && VARIABLES.contains(&v)) {
            Some(p) => {
                let (min, max) = p.range.unwrap_or((v.min, v.max));
                Variable { description: p.description, min, max, ..v }
            }
            None => v,
        })
        .collect()
}

/// The continuous states of Model Exchange, after [`VARIABLES`]: q[i] = `Q_VR_FIRST` + i - 1,
/// then p, der(q), der(p) at +1000 each (i = 1..N).
pub const Q_VR_FIRST: u32 = 1001;
pub const P_VR_FIRST: u32 = 2001;
pub const DER_Q_VR_FIRST: u32 = 3001;
pub const DER_P_VR_FIRST: u32 = 4001;
/// Value reference of FMI 3.0's independent variable `time` (FMI 2.0 declares none).
pub const TIME_VR: u32 = 900;
/// Default N of a build (MAGPIPE_MODES unset).
pub const DEFAULT_MODES: usize = 3;
/// Largest N a build accepts (the core's MAX_MODES is larger; state tables stay readable).
pub const MAX_BUILD_MODES: usize = 32;

/// N of this build from the MAGPIPE_MODES environment variable (default 3).
pub fn modes_from_env(value: Option<&str>) -> Result<usize, String> {
    match value {
        None | Some("") => Ok(DEFAULT_MODES),
        Some(s) => s.trim().parse::<usize>().map_err(|e| format!("MAGPIPE_MODES = {s:?}: {e}")),
    }
}
