"""Model Exchange through FMPy: the same MagPipe.fmu, integrated by FMPy's CVODE,
reproduces the co-simulation results; directional derivatives match finite differences.

Tolerances: statics 1e-5 relative (CVODE rtol 1e-8 against the co-simulation default DOPRI5
at 1e-6 after the transient has decayed), limit cycle eta1 range +-0.01 around the paper's
[-0.54, 0.56] and within 2e-3 of the co-simulation's [-0.5425, 0.5591]."""

import math
from ctypes import c_double

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu

ALPHA = math.pi / 3


def test_validation_reports_no_problem(fmu_path):
    assert validate_fmu(fmu_path) == []


def test_static_deflection_matches_co_simulation(fmu_path, Ba10, T0):
    start = {"v": 4.0, "Ba": Ba10, "alpha": ALPHA, "initial_state": 1}
    out = ["eta1", "zeta1", "theta1"]
    me = simulate_fmu(fmu_path, fmi_type="ModelExchange", start_values=start, stop_time=20 * T0, relative_tolerance=1e-8, output=out)
    cs = simulate_fmu(fmu_path, fmi_type="CoSimulation", start_values=start, stop_time=20 * T0, output_interval=0.1, output=out)
    for name in out:
        assert abs(me[name][-1]) > 1e-3
        assert me[name][-1] == pytest.approx(cs[name][-1], rel=1e-5, abs=1e-8), name
    # At rest in the equilibrium: it stays there.
    assert np.ptp(me["eta1"]) < 1e-6


def test_damped_transient_matches_co_simulation(fmu_path, Ba10, T0):
    # From straight at rest to the static deflection at v = 4 < v_cr (the transient decays).
    start = {"v": 4.0, "Ba": Ba10, "alpha": ALPHA}
    me = simulate_fmu(fmu_path, fmi_type="ModelExchange", start_values=start, stop_time=30 * T0, output_interval=0.1, relative_tolerance=1e-8, output=["eta1"])
    cs = simulate_fmu(fmu_path, fmi_type="CoSimulation", start_values=start, stop_time=30 * T0, output_interval=0.1, output=["eta1"])
    n = min(len(me["time"]), len(cs["time"]))
    assert np.allclose(me["time"][:n], cs["time"][:n])
    assert np.max(np.abs(me["eta1"][:n] - cs["eta1"][:n])) < 1e-4 * np.max(np.abs(cs["eta1"]))


def test_limit_cycle_at_v10(fmu_path, Ba10, T0):
    start = {"v": 10.0, "Ba": Ba10, "alpha": ALPHA, "S": 1, "initial_perturbation": 0.01}
    res = simulate_fmu(fmu_path, fmi_type="ModelExchange", start_values=start, stop_time=200 * T0, output_interval=0.02, relative_tolerance=1e-8, output=["eta1"])
    eta = res["eta1"][res["time"] > 150 * T0]
    lo, hi = eta.min(), eta.max()
    assert lo == pytest.approx(-0.54, abs=0.01) and hi == pytest.approx(0.56, abs=0.01), (lo, hi)
    assert lo == pytest.approx(-0.5425, abs=2e-3) and hi == pytest.approx(0.5591, abs=2e-3), (lo, hi)


def _set_x(fmu, x):
    x = [float(v) for v in x]
    fmu.setContinuousStates((c_double * len(x))(*x), len(x))


def _get(fn, n):
    buf = (c_double * n)()
    fn(buf, n)
    return np.array(buf[:])


def _model(md, unzipped, **start):
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="MagPipe", instanceName="me")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for k, x in start.items():
        (fmu.setInteger if isinstance(x, int) else fmu.setReal)([vr[k]], [x])
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    return fmu, vr


@pytest.mark.parametrize("model", [0, 1])
def test_directional_derivatives_match_finite_differences(md, unzipped, Ba10, model):
    fmu, vr = _model(md, unzipped, v=6.0, Ba=Ba10, alpha=ALPHA, model=model)
    try:
        nx = md.numberOfContinuousStates
        n = nx // 2
        x0 = np.array([0.3, -0.1, 0.05, 0.2, 0.4, -0.3][:n] + [0.2, 0.4, -0.3, 0.1, 0.0, 0.1][:n])
        _set_x(fmu, x0)
        der_vrs = [vr[f"der(q[{i}])"] for i in range(1, n + 1)] + [vr[f"der(p[{i}])"] for i in range(1, n + 1)]
        x_vrs = [vr[f"q[{i}]"] for i in range(1, n + 1)] + [vr[f"p[{i}]"] for i in range(1, n + 1)]
        out_vrs = [vr[k] for k in ("zeta1", "eta1", "theta1", "tip_x", "tip_y")]
        inputs = {"v": 6.0, "Ba": Ba10, "alpha": ALPHA}

        def f(x, u):
            _set_x(fmu, x)
            fmu.setReal([vr[k] for k in u], list(u.values()))
            d = _get(fmu.getDerivatives, nx)
            y = np.array(fmu.getReal(out_vrs))
            return d, y

        for j in range(nx + 3):
            h = 1e-6
            if j < nx:
                xp, xm = x0.copy(), x0.copy()
                xp[j] += h
                xm[j] -= h
                (dp, yp), (dm, ym) = f(xp, inputs), f(xm, inputs)
                known = [x_vrs[j]]
            else:
                k = list(inputs)[j - nx]
                h = h * max(1.0, abs(inputs[k]))
                (dp, yp) = f(x0, {**inputs, k: inputs[k] + h})
                (dm, ym) = f(x0, {**inputs, k: inputs[k] - h})
                known = [vr[k]]
            f(x0, inputs)
            fd_d, fd_y = (dp - dm) / (2 * h), (yp - ym) / (2 * h)
            an_d = np.array(fmu.getDirectionalDerivative(der_vrs, known, [1.0]))
            an_y = np.array(fmu.getDirectionalDerivative(out_vrs, known, [1.0]))
            scale = max(1.0, np.max(np.abs(fd_d)))
            assert np.max(np.abs(an_d - fd_d)) < 1e-5 * scale, (j, an_d, fd_d)
            assert np.max(np.abs(an_y - fd_y)) < 1e-6 * max(1.0, np.max(np.abs(fd_y))), (j, an_y, fd_y)
        # A seed over several knowns is the sum of the columns.
        both = np.array(fmu.getDirectionalDerivative(der_vrs, [x_vrs[0], vr["v"]], [2.0, -1.0]))
        c0 = np.array(fmu.getDirectionalDerivative(der_vrs, [x_vrs[0]], [1.0]))
        cv = np.array(fmu.getDirectionalDerivative(der_vrs, [vr["v"]], [1.0]))
        assert np.allclose(both, 2 * c0 - cv, rtol=1e-12, atol=1e-12)
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_derivatives_are_per_second(md, unzipped, T0):
    fmu, vr = _model(md, unzipped, v=3.0)
    try:
        nx = md.numberOfContinuousStates
        n = nx // 2
        x = np.linspace(0.1, 0.6, nx)
        _set_x(fmu, x)
        d = _get(fmu.getDerivatives, nx)
        assert np.allclose(d[:n], x[n:] / T0, rtol=1e-14)
        assert np.allclose(fmu.getReal([vr[f"der(p[{i}])"] for i in range(1, n + 1)]), d[n:], rtol=0, atol=0)
        assert np.allclose(_get(fmu.getContinuousStates, nx), x, rtol=0, atol=0)
        assert list(_get(fmu.getNominalsOfContinuousStates, nx)) == [1.0] * nx
    finally:
        fmu.terminate()
        fmu.freeInstance()


@pytest.mark.parametrize(
    "start, message",
    [
        ({"model": 2}, "model = 2 rejected: Model Exchange integrates the full model"),
        ({"N": 4}, "in Model Exchange N is fixed by modelDescription.xml"),
        ({"coil_time_constant": 0.1}, "Model Exchange has no coil lag"),
    ],
)
def test_model_exchange_rejects_what_it_cannot_integrate(fmu_path, start, message, capsys):
    with pytest.raises(Exception):
        simulate_fmu(fmu_path, fmi_type="ModelExchange", start_values=start, stop_time=0.1, debug_logging=False,
                     logger=lambda *a: print(a[-1].decode() if isinstance(a[-1], bytes) else a[-1]))
    assert message in capsys.readouterr().out


def test_fmu_state_round_trip_and_interface_checks(md, unzipped, Ba10):
    fmu, vr = _model(md, unzipped, v=5.0, Ba=Ba10, alpha=ALPHA)
    try:
        nx = md.numberOfContinuousStates
        x0 = np.linspace(-0.2, 0.3, nx)
        _set_x(fmu, x0)
        d0 = _get(fmu.getDerivatives, nx)
        state = fmu.getFMUstate()
        blob = fmu.serializeFMUstate(state)
        _set_x(fmu, x0 + 0.1)
        assert not np.allclose(_get(fmu.getDerivatives, nx), d0)
        fmu.setFMUstate(state)
        assert np.array_equal(_get(fmu.getContinuousStates, nx), x0)
        assert np.array_equal(_get(fmu.getDerivatives, nx), d0)
        _set_x(fmu, x0 + 0.1)
        restored = fmu.deSerializeFMUstate(blob)
        fmu.setFMUstate(restored)
        assert np.array_equal(_get(fmu.getContinuousStates, nx), x0)
        fmu.freeFMUstate(state)
        fmu.freeFMUstate(restored)
        # A co-simulation function on a Model Exchange instance is refused.
        do_step = fmu.dll.fmi2DoStep
        from ctypes import c_double as d, c_int, c_uint, c_void_p

        do_step.argtypes, do_step.restype = [c_void_p, d, d, c_int], c_uint
        assert do_step(fmu.component, 0.0, 0.1, 1) == 3  # fmi2Error
    finally:
        fmu.freeInstance()
