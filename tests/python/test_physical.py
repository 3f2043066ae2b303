"""MagPipePhysical.fmu against MagPipe.fmu: the same library under another modelIdentifier, with
the pipe's properties in SI units as parameters and the groups as calculated parameters. The
groups are checked against the paper's eq. 20, 35, 36 written out here; traces against MagPipe
given those groups; the flow velocity v (an output) and U_per_v (a calculated parameter) against
the same groups by hand; bad pipes against fmi2Error with a message."""

import math
import os
import pathlib
import zipfile
from ctypes import c_double

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu

from conftest import ALPHA, pipe_groups as scales, slaves, unzip

ROOT = pathlib.Path(__file__).resolve().parents[2]
PHYSICAL = pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU", ROOT / "target" / "fmu" / "MagPipePhysical.fmu"))
PHYSICAL3 = pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU3", ROOT / "target" / "fmu" / "MagPipePhysical3.fmu"))
ERROR = 3
PIPE = ["L", "outer_diameter", "inner_diameter", "matrix_youngs_modulus", "particle_volume_fraction", "matrix_density",
        "particle_density", "composite_remanence", "kelvin_voigt_coefficient", "fluid_density", "gravity"]
GROUPS = ["beta", "gamma", "mu", "P_per_Ba", "T0"]
# Another pipe than the default: longer, thicker, more particles, heavier fluid, stronger magnet.
OTHER = {"L": 0.5, "outer_diameter": 0.02, "inner_diameter": 0.012, "matrix_youngs_modulus": 2.0e6,
         "particle_volume_fraction": 0.15, "matrix_density": 1100.0, "particle_density": 7600.0, "composite_remanence": 0.12,
         "kelvin_voigt_coefficient": 0.01, "fluid_density": 998.0, "gravity": 9.8}




def close(a, b, rtol):
    return abs(a - b) <= rtol * abs(b)


@pytest.fixture(scope="module")
def phys_path():
    if not PHYSICAL.is_file():
        pytest.fail(f"{PHYSICAL} is missing: build it with `cargo xtask fmu --physical`")
    return str(PHYSICAL)


@pytest.fixture(scope="module")
def phys_md(phys_path):
    return read_model_description(phys_path)


@pytest.fixture(scope="module")
def default_pipe(phys_md):
    return {v.name: float(v.start) for v in phys_md.modelVariables if v.name in PIPE}


@pytest.fixture(scope="module")
def phys_unzipped(phys_path, tmp_path_factory):
    return unzip(phys_path, tmp_path_factory, "MagPipePhysical")


@pytest.fixture
def pslave(phys_md, phys_unzipped):
    yield from slaves(phys_md, phys_unzipped)


def expect_error(call):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == ERROR, e.value


def trace(s, names, steps, h=0.01):
    out = [s.get(*names)]
    for _ in range(steps):
        s.step(h)
        out.append(s.get(*names))
    return np.array(out)


def test_fmpy_validation_and_the_variables(phys_path, phys_md):
    assert validate_fmu(phys_path) == []
    assert phys_md.coSimulation.modelIdentifier == phys_md.modelExchange.modelIdentifier == "MagPipePhysical"
    assert "binaries/linux64/MagPipePhysical.so" in zipfile.ZipFile(phys_path).namelist()
    by = {v.name: v for v in phys_md.modelVariables}
    assert by["U"].causality == "input" and by["U"].unit == "m/s"
    assert all(by[g].causality == "calculatedParameter" and by[g].start is None for g in GROUPS)
    assert all(by[p].causality == "parameter" for p in PIPE)
    assert by["critical_flow_speed"].unit == "m/s" and by["matrix_youngs_modulus"].unit == "Pa"
    for gone in ("critical_velocity", "critical_velocity_error", "dvcr_dBa", "remanence"):
        assert gone not in by
    # v is an output calculated from U alone, at MagPipe's value reference of its input v;
    # U_per_v a calculated parameter in m/s.
    assert by["v"].causality == "output" and by["v"].valueReference == 0 and by["v"].unit == "1"
    assert by["U_per_v"].causality == "calculatedParameter" and by["U_per_v"].unit == "m/s" and by["U_per_v"].start is None
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in phys_md.outputs}
    assert deps["v"] == ["U"]
    assert "composite" in by["composite_remanence"].description and "eq. 20" in by["composite_remanence"].description
    # The calculated parameters are initial unknowns, as FMI 2.0 requires.
    unknowns = {u.variable.name for u in phys_md.initialUnknowns}
    assert set(GROUPS) | {"U_per_v", "v"} <= unknowns


@pytest.mark.parametrize("pipe", ["default", "other"])
def test_calculated_parameters_are_the_papers_groups(pslave, default_pipe, pipe):
    values = default_pipe if pipe == "default" else OTHER
    s = pslave()
    s.set(**values)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    in_init = s.get(*GROUPS)
    s.fmu.exitInitializationMode()
    got = s.get(*GROUPS)
    assert got == in_init
    want = scales(values)
    for name, x in zip(GROUPS, got):
        assert close(x, want[name], 1e-13), (name, x, want[name])
    if pipe == "default":
        # The elastomer pipe of docs/fmu.md: the paper's groups to three digits.
        assert close(got[0], 0.142, 5e-4) and close(got[1], 18.9, 5e-4) and close(got[2], 5e-3, 5e-3)


@pytest.mark.parametrize("pipe", ["default", "other"])
def test_flow_velocity_and_U_per_v_are_the_groups_by_hand(pslave, default_pipe, pipe):
    # U_per_v = 1 / (L sqrt(M/EI)) and v = U / U_per_v (eq. 20), to 1e-12: before and after
    # initialisation, after a new U between steps and where a ramp of U ended.
    values = default_pipe if pipe == "default" else OTHER
    want = scales(values)["U_per_v"]
    s = pslave()
    s.set(**values, U=4.0)
    assert close(s.get("U_per_v")[0], want, 1e-12)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    assert close(s.get("v")[0], 4.0 / want, 1e-12)
    s.fmu.exitInitializationMode()
    k, v = s.get("U_per_v", "v")
    assert close(k, want, 1e-12) and close(v, 4.0 / want, 1e-12)
    s.set(U=6.5)
    s.step(0.01)
    assert close(s.get("v")[0], 6.5 / want, 1e-12)
    s.fmu.setRealInputDerivatives([s.vr["U"]], [1], [2.0])
    s.step(0.5)
    u, v = s.get("U", "v")
    assert close(u, 7.5, 1e-14) and close(v, 7.5 / want, 1e-12)
    # A calculated parameter and an output: neither can be set.
    for name in ("U_per_v", "v"):
        expect_error(lambda: s.set(**{name: 1.0}))


def test_flow_velocity_and_U_per_v_in_fmi3(phys_path):
    # MagPipePhysical3.fmu: the same variables from the same list, v and U_per_v recorded by FMPy.
    if not PHYSICAL3.is_file():
        pytest.fail(f"{PHYSICAL3} is missing: build it with `cargo xtask fmu --physical --fmi3`")
    md3 = read_model_description(str(PHYSICAL3))
    by = {v.name: v for v in md3.modelVariables}
    assert by["v"].causality == "output" and by["v"].valueReference == 0
    assert by["U_per_v"].causality == "calculatedParameter" and by["U_per_v"].unit == "m/s"
    assert "composite_remanence" in by and "remanence" not in by
    want = scales({**read_physical_defaults(phys_path), **OTHER})
    r = simulate_fmu(str(PHYSICAL3), stop_time=0.1, output_interval=0.05, start_values={**OTHER, "U": 3.0}, output=["v", "U_per_v"])
    assert all(close(x, want["U_per_v"], 1e-12) for x in r["U_per_v"])
    assert all(close(x, 3.0 / want["U_per_v"], 1e-12) for x in r["v"])


def regular_twin(slave, groups, L, **inputs):
    """MagPipe.fmu with the groups of a physical pipe."""
    s = slave()
    s.init(**{k: groups[k] for k in GROUPS}, L=L, **inputs)
    return s


@pytest.mark.parametrize("pipe", ["default", "other"])
def test_both_fmus_agree_on_the_flutter_scene(slave, pslave, default_pipe, pipe):
    # The README's flutter scene: v = 10, P = 10, alpha = pi/3 from the equilibrium with q1 + 1e-3.
    values = default_pipe if pipe == "default" else OTHER
    g = scales(values)
    scene = {"alpha": ALPHA, "initial_state": 1, "initial_perturbation": 1e-3}
    p = pslave()
    p.set(**values)
    p.init(U=10.0 * g["U_per_v"], Ba=10.0 / g["P_per_Ba"], **scene)
    exact = dict(zip(GROUPS, p.get(*GROUPS)))
    r = regular_twin(slave, exact, values["L"], v=10.0, Ba=10.0 / exact["P_per_Ba"], **scene)
    names = ["tip_x", "tip_y", "eta1", "stability_margin"]
    steps = 300 if pipe == "default" else 150
    a, b = trace(p, names, steps), trace(r, names, steps)
    # Flutter: the tip moves by a good fraction of L.
    assert np.ptp(a[:, 1]) > 0.1 * values["L"]
    for k, name in enumerate(names):
        scale = np.max(np.abs(b[:, k]))
        assert np.max(np.abs(a[:, k] - b[:, k])) <= 1e-10 * scale, name


def test_critical_flow_speed_is_critical_velocity_in_metres_per_second(slave, pslave, default_pipe):
    for values in (default_pipe, OTHER):
        g = scales(values)
        p = pslave()
        p.set(**values)
        p.init(Ba=10.0 / g["P_per_Ba"], alpha=ALPHA)
        exact = dict(zip(GROUPS, p.get(*GROUPS)))
        r = regular_twin(slave, exact, values["L"], Ba=10.0 / exact["P_per_Ba"], alpha=ALPHA)
        (ucr,), (vcr,) = p.get("critical_flow_speed"), r.get("critical_velocity")
        assert close(ucr, vcr * g["U_per_v"], 1e-12), (ucr, vcr, g["U_per_v"])
    # docs/fmu.md: v_cr = 7.06 at P = 10, alpha = pi/3 is a water speed of 9.25 m/s in the default pipe.
    p = pslave()
    p.init(Ba=10.0 / scales(default_pipe)["P_per_Ba"], alpha=ALPHA)
    assert abs(p.get("critical_flow_speed")[0] - 9.25) < 0.01


def test_length_alone_changes_the_groups_and_the_equilibrium(slave, pslave, default_pipe):
    # L from 0.47 m to 0.6 m: beta stays, gamma grows as L^3, T0 and P_per_Ba as L^2, mu falls as
    # 1/L^2, and U per v as 1/L; the same U and Ba then bend the pipe differently (not a rescaling).
    r = 0.6 / default_pipe["L"]
    s, t = pslave(), pslave()
    inputs = {"U": 5.0, "Ba": 0.03, "alpha": ALPHA, "initial_state": 1}
    s.init(**inputs)
    t.set(L=0.6)
    t.init(**inputs)
    a, b = dict(zip(GROUPS, s.get(*GROUPS))), dict(zip(GROUPS, t.get(*GROUPS)))
    assert a["beta"] == b["beta"]
    for name, power in (("gamma", 3), ("T0", 2), ("P_per_Ba", 2), ("mu", -2)):
        assert close(b[name], a[name] * r**power, 1e-13), name
    assert close(scales({**default_pipe, "L": 0.6})["U_per_v"], scales(default_pipe)["U_per_v"] / r, 1e-13)
    # The static deflection, as a fraction of L, is another one ...
    ya, yb = s.get("tip_y")[0] / default_pipe["L"], t.get("tip_y")[0] / 0.6
    assert abs(ya - yb) > 0.1 * abs(ya), (ya, yb)
    # ... and it is MagPipe's with the groups of the longer pipe computed here.
    g = scales({**default_pipe, "L": 0.6})
    twin = regular_twin(slave, g, 0.6, v=5.0 / g["U_per_v"], Ba=0.03, alpha=ALPHA, initial_state=1)
    assert close(t.get("tip_y")[0], twin.get("tip_y")[0], 1e-10)
    assert close(t.get("stability_margin")[0], twin.get("stability_margin")[0], 1e-8)


@pytest.mark.parametrize(
    "name,value,words",
    [
        ("inner_diameter", float("nan"), "inner_diameter = NaN rejected: not a finite number"),
        ("inner_diameter", -0.001, "inner_diameter = -0.001 rejected: must be > 0: the pipe conveys fluid"),
        ("inner_diameter", 0.0, "must be > 0: the pipe conveys fluid"),
        ("outer_diameter", 0.0, "outer_diameter = 0 rejected: must be in [1e-9, 1000]"),
        ("matrix_density", -1030.0, "matrix_density = -1030 rejected: must be > 0: a density"),
        ("matrix_density", 2e5, "matrix_density = 200000 rejected: must be in [0, 1e5]"),
        ("fluid_density", 1e-4, "fluid_density = 0.0001 rejected: must be in [0.001, 1e5]"),
        ("particle_density", 0.0, "particle_density = 0 rejected: must be > 0: a density"),
        ("fluid_density", 0.0, "must be > 0: the pipe conveys fluid"),
        ("matrix_youngs_modulus", -3e6, "matrix_youngs_modulus = -3000000 rejected: must be in [1, 1e13]"),
        ("particle_volume_fraction", 0.8, "particle_volume_fraction = 0.8 rejected: must be in [0, 0.7]"),
        ("particle_volume_fraction", 1.0, "must be in [0, 0.7]"),
        ("particle_volume_fraction", -0.1, "must be in [0, 0.7]"),
        ("kelvin_voigt_coefficient", -1e-3, "kelvin_voigt_coefficient = -0.001 rejected: must be in [0, 1000]"),
        ("composite_remanence", float("inf"), "composite_remanence = inf rejected: not a finite number"),
        ("gravity", 2e3, "gravity = 2000 rejected: must be in [-1000, 1000]"),
        ("L", 0.0, "L = 0 rejected: must be in [1e-6, 10000]"),
        ("U", float("nan"), "U = NaN rejected: not a finite number"),
        ("gamma", 20.0, "gamma cannot be set at all (a calculated parameter: set the pipe's properties)"),
        ("T0", 1.0, "T0 cannot be set at all (a calculated parameter"),
    ],
)
def test_bad_properties_are_refused_when_set(pslave, name, value, words):
    s = pslave()
    expect_error(lambda: s.set(**{name: value}))
    assert words in s.text(), s.text()
    usable(s)


@pytest.mark.parametrize(
    "values,words",
    [
        ({"inner_diameter": 0.02}, "inner_diameter = 0.02 rejected: must be below outer_diameter = 0.0157 m: the bore lies inside the wall"),
        ({"inner_diameter": 0.0157}, "must be below outer_diameter"),
        ({"L": 10.0}, "this pipe gives gamma = (m+M) L^3 g / EI = 18"),
        ({"kelvin_voigt_coefficient": 20.0}, "this pipe gives mu = kelvin_voigt_coefficient / T0 = 21"),
        ({"U": 200.0}, "U = 200 rejected: beyond |U| <= 131.069 m/s (100 U_per_v), the most this pipe takes (U_per_v = 1.31069 m/s)"),
        # (with the default composite_remanence: a smaller one could still make Ba acceptable)
        ({"Ba": 200.0}, "Ba = 200 rejected: beyond |Ba| <= 172.634 T (1e4 / P_per_Ba), the most this pipe takes (P_per_Ba = 57.9261 per tesla) (Ba is in tesla: 200 mT would be Ba = 0.2)"),
    ],
)
def test_pipes_that_cannot_exist_are_refused_at_initialisation(pslave, values, words):
    # Each value is acceptable alone (the others could still change): the combination is checked
    # when the groups are needed, here by fmi2ExitInitializationMode.
    s = pslave()
    s.set(**values)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    expect_error(s.fmu.exitInitializationMode)
    assert words in s.text(), s.text()
    usable(s)
    # Reading a calculated parameter in initialisation mode says the same.
    s.fmu.reset()
    s.messages.clear()
    s.set(**values)
    s.fmu.enterInitializationMode()
    expect_error(lambda: s.get("gamma"))
    assert words in s.text(), s.text()
    usable(s)


def usable(s):
    """A reset instance runs a normal step."""
    s.fmu.reset()
    s.init(U=3.0)
    s.step(0.05)
    assert all(math.isfinite(x) for x in s.get("eta1", "tip_x", "critical_flow_speed", "beta"))


def test_properties_may_be_set_in_any_order(phys_path):
    # simulate_fmu sets the start values one by one; a bore wider than the default outer
    # diameter is fine as long as the outer one is set too.
    r = simulate_fmu(phys_path, stop_time=0.05, start_values={"inner_diameter": 0.02, "outer_diameter": 0.03, "U": 2.0},
                     output=["beta", "gamma", "T0"])
    want = scales({**read_physical_defaults(phys_path), "inner_diameter": 0.02, "outer_diameter": 0.03})
    assert close(r["beta"][-1], want["beta"], 1e-13) and close(r["T0"][-1], want["T0"], 1e-13)


def test_a_pipe_too_short_for_a_slender_beam_warns_at_initialisation(pslave):
    # Diameters typed in millimetres for a 0.3 m pipe: 6 m and 3 m. The pipe can be computed (its
    # groups are within MagPipe's ranges), but L / outer_diameter = 0.05 is far from a beam.
    s = pslave(logging_on=True)
    s.init(L=0.3, outer_diameter=6.0, inner_diameter=3.0)
    warned = [m for status, _, m in s.messages if status == 1]
    assert warned == ["L / outer_diameter = 0.3 / 6 = 0.05 is below 10: the slender-beam model is not valid for so short or "
                      "thick a pipe; the results are computed but not verified (the diameters are in metres: 6 mm would be "
                      "outer_diameter = 0.006)"], s.messages
    s.step(0.01)
    assert not [m for status, _, m in s.messages if status == 1][1:], "once, at initialisation"
    # The default pipe is 30 outer diameters long: no warning.
    t = pslave(logging_on=True)
    t.init(U=3.0, Ba=0.03, alpha=ALPHA)
    t.step(0.01)
    assert all(status == 0 for status, _, _ in t.messages), t.messages


def read_physical_defaults(path):
    return {v.name: float(v.start) for v in read_model_description(path).modelVariables if v.name in PIPE}


def test_after_initialisation_a_bad_flow_speed_is_refused_at_once(pslave):
    s = pslave()
    s.init(U=5.0)
    s.step(0.01)
    expect_error(lambda: s.set(U=500.0))
    assert "U = 500 rejected: beyond |U| <= 131.069 m/s (100 U_per_v)" in s.text(), s.text()
    assert s.get("U")[0] == 5.0
    usable(s)
    # The field too: after initialisation P_per_Ba is final.
    s.step(0.01)
    expect_error(lambda: s.set(Ba=200.0))
    assert "Ba = 200 rejected: beyond |Ba| <= 172.634 T" in s.text() and "(Ba is in tesla: 200 mT would be Ba = 0.2)" in s.text(), s.text()
    usable(s)
    # Parameters are fixed after initialisation, the pipe's properties too.
    s.messages.clear()
    expect_error(lambda: s.set(L=0.5))
    assert "L cannot be set after initialisation" in s.text()


def test_fmu_states_keep_the_pipe(pslave, phys_md, phys_unzipped):
    a = pslave()
    a.set(**OTHER)
    a.init(U=6.0, Ba=0.02, alpha=ALPHA, initial_perturbation=0.01)
    a.step(0.05)
    blob, saved = a.fmu.serializeFMUstate(a.fmu.getFMUstate()), a.time
    after = trace(a, ["tip_y", "critical_flow_speed"], 20)
    b = pslave()
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.time = saved
    assert b.get("L", "inner_diameter", "U", "gamma") == [OTHER["L"], OTHER["inner_diameter"], 6.0, a.get("gamma")[0]]
    assert np.array_equal(trace(b, ["tip_y", "critical_flow_speed"], 20), after)


def test_flow_speed_ramp_ends_where_it_should(pslave):
    # dU/dt = 2 m/s^2 over a 0.5 s step: U reads 1 + 1 = 2 m/s afterwards, v moved along the ramp.
    s = pslave()
    s.init(U=1.0)
    s.fmu.setRealInputDerivatives([s.vr["U"]], [1], [2.0])
    s.step(0.5)
    assert close(s.get("U")[0], 2.0, 1e-14)


def test_directional_derivative_with_respect_to_U(phys_md, phys_unzipped, default_pipe):
    # Model Exchange: d der(p) / dU = d der(p) / dv / (U per v), against central differences in U.
    fmu = FMU2Model(guid=phys_md.guid, unzipDirectory=phys_unzipped, modelIdentifier="MagPipePhysical", instanceName="me")
    fmu.instantiate()
    vr = {v.name: v.valueReference for v in phys_md.modelVariables}
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["U"], vr["Ba"], vr["alpha"]], [6.0, 0.03, ALPHA])
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        nx = phys_md.numberOfContinuousStates
        x = [0.3, -0.1, 0.05, 0.2, 0.4, -0.3][:nx]
        fmu.setContinuousStates((c_double * nx)(*x), nx)
        der = [vr[f"der(p[{i}])"] for i in range(1, nx // 2 + 1)]

        def d_at(u):
            fmu.setReal([vr["U"]], [u])
            buf = (c_double * nx)()
            fmu.getDerivatives(buf, nx)
            return np.array(buf[nx // 2:])

        h = 1e-5
        fd = (d_at(6.0 + h) - d_at(6.0 - h)) / (2 * h)
        d_at(6.0)
        an = np.array(fmu.getDirectionalDerivative(der, [vr["U"]], [1.0]))
        assert np.max(np.abs(an - fd)) < 1e-6 * max(1.0, np.max(np.abs(fd))), (an, fd)
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_fmi3_physical_fmu_gives_the_same_trace(phys_path, tmp_path):
    if not PHYSICAL3.is_file():
        pytest.fail(f"{PHYSICAL3} is missing: build it with `cargo xtask fmu --physical --fmi3`")
    assert validate_fmu(str(PHYSICAL3)) == []
    start = {"U": 5.0, "Ba": 0.01, "alpha": ALPHA, "initial_perturbation": 0.01, **OTHER}
    out = ["tip_x", "tip_y", "critical_flow_speed"]
    r2 = simulate_fmu(phys_path, stop_time=1.0, output_interval=0.01, start_values=start, output=out)
    r3 = simulate_fmu(str(PHYSICAL3), stop_time=1.0, output_interval=0.01, start_values=start, output=out)
    for name in out:
        assert np.array_equal(r2[name], r3[name]), name
