"""The model description: valid for FMPy, with the variables, units and structure of docs/fmu.md."""

import math
import zipfile

from fmpy.validation import validate_fmu

INPUTS = {"v": "1", "Ba": "T", "alpha": "rad"}
PARAMETERS = [
    "beta", "gamma", "mu", "S", "N", "P_per_Ba", "T0", "L", "model", "solver", "tolerance",
    "rk4_step", "nodes_per_panel", "initial_state", "initial_perturbation", "flow_impulse",
    "coil_time_constant", "max_rhs_per_step", "buckling_side", "target_accuracy", "magnetisation_segments",
]
PARAMETERS += [f"{a}[{k}]" for a in ("segment_end", "magnetisation", "magnetisation_angle") for k in range(1, 17)]
PARAMETERS += ["model_tolerance"]
OUTPUTS = ["zeta1", "eta1", "theta1", "tip_x", "tip_y", "critical_velocity", "stability_margin"]
OUTPUTS += [f"shape_x[{k}]" for k in range(21)] + [f"shape_y[{k}]" for k in range(21)]
OUTPUTS += ["instability", "stable_equilibria", "critical_velocity_error", "tip_error", "modes_used", "dvcr_dBa", "dvcr_dalpha"]
OUTPUTS += ["active_model"]


def test_fmpy_validation_reports_no_problem(fmu_path):
    assert validate_fmu(fmu_path) == []


def test_archive_layout(fmu_path):
    names = zipfile.ZipFile(fmu_path).namelist()
    assert "modelDescription.xml" in names
    assert "binaries/linux64/MagPipe.so" in names


def states(md):
    n = int(next(v for v in md.modelVariables if v.name == "N").start)
    return [f"q[{i}]" for i in range(1, n + 1)] + [f"p[{i}]" for i in range(1, n + 1)]


def test_variables_causality_and_units(md):
    by_name = {v.name: v for v in md.modelVariables}
    x = states(md)
    assert set(by_name) == set(INPUTS) | set(PARAMETERS) | set(OUTPUTS) | set(x) | {f"der({s})" for s in x}
    for name, unit in INPUTS.items():
        v = by_name[name]
        assert (v.causality, v.variability, v.type, v.unit) == ("input", "continuous", "Real", unit)
        assert float(v.start) == 0.0
    for name in PARAMETERS:
        assert by_name[name].causality == "parameter"
    for name in OUTPUTS:
        integer = name in ("instability", "stable_equilibria", "modes_used", "active_model")
        assert (by_name[name].causality, by_name[name].type) == ("output", "Integer" if integer else "Real")
    for name in ["tip_x", "tip_y"] + [n for n in OUTPUTS if n.startswith("shape_")]:
        assert by_name[name].unit == "m" and by_name[name].displayUnit == "mm"
    assert by_name["alpha"].displayUnit == "deg"
    assert (by_name["S"].type, by_name["N"].type, by_name["flow_impulse"].type) == ("Integer", "Integer", "Boolean")
    # The choices are Enumerations with named items (read and written as Integers).
    types = {t.name: t for t in md.typeDefinitions}
    for name, declared, items in [
        ("model", "ModelRung", ["exact", "cubic", "linear", "quasistatic", "auto"]),
        ("solver", "Integrator", ["auto", "rk4", "dopri5", "radau5", "dop853"]),
        ("initial_state", "InitialState", ["straight", "equilibrium"]),
    ]:
        v = by_name[name]
        assert v.type == "Enumeration" and v.declaredType.name == declared, name
        assert [(i.name, int(i.value)) for i in types[declared].items] == [(n, k) for k, n in enumerate(items)]
    # Quantities, the validated input ranges and the margin per second.
    assert (by_name["Ba"].quantity, by_name["alpha"].quantity, by_name["tip_y"].quantity) == ("MagneticFluxDensity", "Angle", "Length")
    assert (float(by_name["v"].min), float(by_name["v"].max)) == (0.0, 20.0)
    ppb = float(by_name["P_per_Ba"].start)
    assert math.isclose(float(by_name["Ba"].max), 100.0 / ppb, rel_tol=1e-4) and float(by_name["Ba"].min) == -float(by_name["Ba"].max)
    assert by_name["stability_margin"].unit == "1/s"
    assert (by_name["dvcr_dBa"].unit, by_name["dvcr_dalpha"].unit) == ("1/T", "1/rad")
    assert md.defaultExperiment.tolerance is not None and float(md.defaultExperiment.tolerance) == 1e-6
    # Every variable is described; every unit used is declared with its display units.
    units = {u.name: {d.name for d in u.displayUnits} for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.unit:
            assert v.unit in units, v.name
            if v.displayUnit:
                assert v.displayUnit in units[v.unit], v.name


def test_model_structure_and_capabilities(md):
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    by_name = {v.name: v for v in md.modelVariables}
    x = states(md)
    n = len(x) // 2
    assert [u.variable for u in md.outputs] == outputs
    assert [u.variable.name for u in md.derivatives] == [f"der({s})" for s in x]
    assert all(u.variable.derivative is by_name[s] for u, s in zip(md.derivatives, x))
    assert [u.variable for u in md.initialUnknowns] == outputs + [by_name[s] for s in x] + [u.variable for u in md.derivatives]
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    # The shape depends on q only; der(q) on p, der(p) on every state and input.
    assert deps["eta1"] == x[:n] and deps["shape_y[20]"] == x[:n]
    dd = {u.variable.name: [d.name for d in u.dependencies] for u in md.derivatives}
    assert dd["der(q[1])"] == ["p[1]"] and dd["der(p[1])"] == x + ["v", "Ba", "alpha"]
    assert deps["critical_velocity"] == deps["dvcr_dBa"] == deps["dvcr_dalpha"] == ["Ba", "alpha"]
    assert deps["stability_margin"] == ["v", "Ba", "alpha"]
    assert deps["instability"] == ["Ba", "alpha"] and deps["stable_equilibria"] == ["v", "Ba", "alpha"]
    assert deps["active_model"] == ["v", "Ba", "alpha"]
    for name in ("instability", "stable_equilibria", "active_model"):
        assert (by_name[name].type, by_name[name].variability) == ("Integer", "discrete")
    cs = md.coSimulation
    assert cs.modelIdentifier == "MagPipe"
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canInterpolateInputs and cs.maxOutputDerivativeOrder == 0
    me = md.modelExchange
    assert me.modelIdentifier == "MagPipe" and me.providesDirectionalDerivative
    assert me.canGetAndSetFMUstate and me.canSerializeFMUstate
    assert md.numberOfEventIndicators == 0
    assert md.defaultExperiment.stopTime is not None and md.defaultExperiment.stepSize is not None
    assert {"logStatusError", "logStatusWarning", "logSolver", "logAll"} <= {c.name for c in md.logCategories}


def test_defaults(start):
    assert (start["beta"], start["gamma"], start["mu"], start["S"], start["N"]) == (0.142, 18.9, 0.005, 1, 3)
    assert start["L"] == 0.47
    # The example pipe is sized to the paper's gamma: T0 = L^2 sqrt((m+M)/EI) and
    # gamma = (m+M) L^3 g / EI give T0 = sqrt(gamma L / g) (checked here independently of the
    # Rust test that compares the XML with PhysicalPipe::derive()).
    assert math.isclose(start["T0"], math.sqrt(18.9 * 0.47 / 9.81), rel_tol=1e-3)
    assert 230 < start["P_per_Ba"] < 250
    assert start["flow_impulse"] is True
