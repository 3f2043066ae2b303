"""The exported linearisation (`cargo xtask linearise`, loaded by examples/magpipe_linear.py)
predicts the FMU's response to small input steps.

For each input (v, Ba, alpha) the FMU starts at rest in the static equilibrium
(initial_state = 1) and the input is stepped by +d and by -d at t = 0; the central difference
(y+ - y-) / 2 of the simulated outputs (zeta1, eta1, theta1) over 6 s is compared with the
linear model's exact step response (matrix exponential; a step of v includes the flow impulse
x += E dv). The steps are a few per cent of the operating values, so the central difference
differs from the linear response by O(d^3) plus the integrator's error (rtol 1e-6): the
tolerance is 1% of the peak response (measured: at most 1.7e-3 of it, for zeta1 after a step of
v at S = 2; 1e-4 to 1e-3 elsewhere).
"""

import math
import sys
import pathlib

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples"))
import magpipe_linear as ml  # noqa: E402
from magpipe_fmu import Pipe  # noqa: E402

OUT = ("zeta1", "eta1", "theta1")
H, T_END = 0.01, 6.0

# (S, operating point in FMU units, steps of (v, Ba, alpha))
CASES = [
    (1, dict(v=4.0, Ba=0.02, alpha=1.0), dict(v=0.1, Ba=1e-3, alpha=0.02)),
    (2, dict(v=2.0, Ba=0.05, alpha=2.0), dict(v=0.05, Ba=2e-3, alpha=0.03)),
]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"S{c[0]}")
def case(request, fmu_path):
    S, op, steps = request.param
    return S, op, steps, ml.linearise(S=S, **op)


def simulate(S, op, du):
    pipe = Pipe(S=S, initial_state=1, **op)
    y0 = np.array(pipe.get(*OUT))
    pipe.set(**{k: op[k] + x for k, x in du.items()})
    ys = []
    for _ in range(int(round(T_END / H))):
        pipe.step(H)
        ys.append(pipe.get(*OUT))
    pipe.free()
    return y0, np.array(ys)


def test_json_layout_and_units(case):
    S, op, _, lin = case
    n = lin.parameters["N"]
    assert lin.A.shape == (2 * n, 2 * n) and lin.B.shape == (2 * n, 3) and lin.C.shape == (3, 2 * n)
    assert lin.inputs == ["v", "Ba", "alpha"] and lin.outputs == list(OUT)
    # x = (q - q_s, dq/dt): the q rows of A are (0, I), B and E act on the rates only.
    assert np.array_equal(lin.A[:n, :n], np.zeros((n, n))) and np.array_equal(lin.A[:n, n:], np.eye(n))
    assert not lin.B[:n].any() and not lin.E[:n].any() and not lin.D.any()
    # The seconds model is the tau model in other units: eigenvalues scale by 1/T0, the Ba
    # column is the P column times P_per_Ba.
    dimless = lin.raw["dimensionless"]
    ev_tau = np.sort_complex(np.linalg.eigvals(np.array(dimless["a"])))
    assert np.allclose(np.sort_complex(np.linalg.eigvals(lin.A)) * lin.T0, ev_tau, rtol=1e-9, atol=1e-9)
    bp = np.array(dimless["b"])[n:, 1]
    assert np.allclose(lin.B[n:, 1] * lin.T0**2, bp * lin.P_per_Ba, rtol=1e-12)
    assert lin.raw["operating_point"]["P"] == pytest.approx(op["Ba"] * lin.P_per_Ba, rel=1e-12)


def test_equilibrium_and_margin_agree_with_fmu(case):
    S, op, _, lin = case
    pipe = Pipe(S=S, initial_state=1, **op)
    y0 = np.array(pipe.get(*OUT))
    margin = pipe.get1("stability_margin")  # 1/s
    pipe.free()
    assert np.allclose(y0, lin.y_s, atol=1e-9)
    assert lin.raw["stable"] and margin < 0
    assert max(lin.eigenvalues.real) == pytest.approx(margin, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("name", ["v", "Ba", "alpha"])
def test_step_response_matches_fmu_finite_difference(case, name):
    S, op, steps, lin = case
    d = steps[name]
    _, yp = simulate(S, op, {name: d})
    _, ym = simulate(S, op, {name: -d})
    fd = (yp - ym) / 2.0
    t = H * np.arange(1, len(fd) + 1)
    pred = ml.step_response(lin, name, d, t)
    peak = np.abs(pred).max(axis=0)
    assert peak.min() > 1e-5, "the step moves every output"
    err = np.abs(fd - pred).max(axis=0)
    for k, o in enumerate(OUT):
        assert err[k] <= 0.01 * peak[k], f"{name} -> {o}: max error {err[k]:.3e} vs peak {peak[k]:.3e}"
    # And the static gain: the last second of the response sits at dc_gain * d (the response
    # has decayed by then: every eigenvalue has Re < -0.5/s here).
    assert max(lin.eigenvalues.real) < -0.5
    j = lin.input_index(name)
    assert np.allclose(fd[-100:].mean(axis=0), lin.dc_gain()[:, j] * d, atol=0.02 * peak.max())
