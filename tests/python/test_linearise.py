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

`cargo xtask linearise --physical` (MagPipePhysical.fmu's units: U in m/s, Ba in T, the tip in
m) is the same dimensionless model scaled by the pipe's T0, U_per_v, P_per_Ba and L: checked
against the scales of the paper's eq. 20, 35, 36 written out here (to 1e-12), its eigenvalues
against the dimensionless ones over T0 and against MagPipe's linearisation with the same groups,
and its response to a step of U against MagPipePhysical.fmu's (central difference, as above;
tolerance 1% of the peak).
"""

import math
import os
import sys
import pathlib

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples"))
import magpipe_linear as ml  # noqa: E402
from magpipe_fmu import Pipe  # noqa: E402
from fmpy import read_model_description  # noqa: E402

from conftest import pipe_groups as pipe_scales, slaves, unzip  # noqa: E402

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


# ----- MagPipePhysical.fmu's units: cargo xtask linearise --physical -------------------------

PHYSICAL = pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU", pathlib.Path(__file__).resolve().parents[2] / "target" / "fmu" / "MagPipePhysical.fmu"))
PIPE_OUT = ("tip_x", "tip_y", "theta1")
OTHER_PIPE = {"L": 0.5, "outer_diameter": 0.02, "inner_diameter": 0.012, "matrix_youngs_modulus": 2.0e6,
              "particle_volume_fraction": 0.15, "matrix_density": 1100.0, "particle_density": 7600.0,
              "composite_remanence": 0.12, "kelvin_voigt_coefficient": 0.01, "fluid_density": 998.0, "gravity": 9.8}
# (name, the pipe's properties besides the defaults, S, operating point in SI, step of U in m/s)
PHYSICAL_CASES = [
    ("default", {}, 1, dict(U=5.0, Ba=0.02, alpha=1.0), 0.13),
    ("other", OTHER_PIPE, 2, dict(U=2.6, Ba=0.02, alpha=1.0), 0.09),
]




@pytest.fixture(scope="module")
def phys_md():
    if not PHYSICAL.is_file():
        pytest.fail(f"{PHYSICAL} is missing: build it with `cargo xtask fmu --physical`")
    return read_model_description(str(PHYSICAL))


@pytest.fixture(scope="module")
def phys_unzipped(phys_md, tmp_path_factory):
    return unzip(str(PHYSICAL), tmp_path_factory, "MagPipePhysical")


@pytest.fixture(scope="module")
def default_pipe(phys_md):
    names = set(OTHER_PIPE)
    return {v.name: float(v.start) for v in phys_md.modelVariables if v.name in names}


@pytest.fixture(scope="module", params=PHYSICAL_CASES, ids=lambda c: c[0])
def pcase(request, default_pipe):
    _, extra, S, op, dU = request.param
    pipe = {**default_pipe, **extra}
    return pipe, S, op, dU, ml.linearise_physical(S=S, **op, **extra)


def test_physical_json_is_the_dimensionless_model_in_si_units(pcase):
    pipe, S, op, _, lin = pcase
    n = lin.parameters["N"]
    assert lin.inputs == ["U", "Ba", "alpha"] and lin.outputs == list(PIPE_OUT)
    assert lin.raw["input_units"] == ["m/s", "T", "rad"] and lin.raw["output_units"] == ["m", "m", "rad"]
    # The groups and scales are the paper's, computed here.
    want = pipe_scales(pipe)
    for name, x in want.items():
        assert lin.parameters[name] == pytest.approx(x, rel=1e-12), name
    for name, x in pipe.items():
        assert lin.parameters[name] == x, name
    T0, k, kp, L = want["T0"], want["U_per_v"], want["P_per_Ba"], pipe["L"]
    point = lin.raw["operating_point"]
    assert point["v"] == pytest.approx(op["U"] / k, rel=1e-12) and point["P"] == pytest.approx(op["Ba"] * kp, rel=1e-12)
    assert list(lin.u_s) == [op["U"], op["Ba"], op["alpha"]]
    # The eigenvalues (per second) are the dimensionless ones (per tau) over T0.
    dimless = lin.raw["dimensionless"]
    ev_tau = np.sort_complex(np.linalg.eigvals(np.array(dimless["a"])))
    assert np.allclose(np.sort_complex(np.linalg.eigvals(lin.A)) * T0, ev_tau, rtol=1e-9, atol=1e-9)
    assert np.allclose(np.sort_complex(lin.eigenvalues) * T0, ev_tau, rtol=1e-9, atol=1e-9)
    # The columns of U and Ba, E per m/s^2 and the tip rows in metres.
    b, e, c = np.array(dimless["b"]), np.array(dimless["e"]), np.array(dimless["c"])
    assert np.allclose(lin.B[n:, 0] * T0**2 * k, b[n:, 0], rtol=1e-12, atol=0)
    assert np.allclose(lin.B[n:, 1] * T0**2, b[n:, 1] * kp, rtol=1e-12, atol=0)
    assert np.allclose(lin.B[n:, 2] * T0**2, b[n:, 2], rtol=1e-12, atol=0)
    assert np.allclose(lin.E[n:] * T0 * k, e[n:], rtol=1e-12, atol=0)
    assert np.allclose(lin.C[:2], L * c[:2], rtol=1e-12, atol=0) and np.array_equal(lin.C[2], c[2])
    ys = dimless["y_s"]
    assert np.allclose(lin.y_s, [L * (1 + ys[0]), L * ys[1], ys[2]], rtol=1e-12, atol=0)
    # And MagPipe's linearisation with these groups at v = U / U_per_v has the same A and eigenvalues.
    regular = ml.linearise(v=op["U"] / k, Ba=op["Ba"], alpha=op["alpha"], S=S,
                           **{g: lin.parameters[g] for g in ("beta", "gamma", "mu", "P_per_Ba", "T0")})
    assert np.allclose(regular.A, lin.A, rtol=1e-12, atol=1e-12)
    assert np.allclose(np.sort_complex(regular.eigenvalues), np.sort_complex(lin.eigenvalues), rtol=1e-12, atol=1e-12)
    assert np.allclose(regular.B[:, 0], lin.B[:, 0] * k, rtol=1e-12, atol=0)


def test_physical_step_of_U_matches_the_fmu(pcase, phys_md, phys_unzipped):
    pipe, S, op, dU, lin = pcase
    make = slaves(phys_md, phys_unzipped)
    new = next(make)

    def simulate(du):
        s = new()
        s.fmu.setInteger([s.vr["S"], s.vr["initial_state"]], [S, 1])
        s.init(**pipe, **op)
        y0 = np.array(s.get(*PIPE_OUT))
        s.set(U=op["U"] + du)
        ys = []
        for _ in range(int(round(T_END / H))):
            s.step(H)
            ys.append(s.get(*PIPE_OUT))
        return y0, np.array(ys)

    try:
        y0, yp = simulate(dU)
        _, ym = simulate(-dU)
    finally:
        next(make, None)
    # The FMU starts in the equilibrium the model is linearised about.
    assert np.allclose(y0, lin.y_s, rtol=0, atol=1e-9 * pipe["L"])
    fd = (yp - ym) / 2.0
    t = H * np.arange(1, len(fd) + 1)
    pred = ml.step_response(lin, "U", dU, t)
    peak = np.abs(pred).max(axis=0)
    assert peak.min() > 1e-6, "the step moves every output"
    err = np.abs(fd - pred).max(axis=0)
    for k, o in enumerate(PIPE_OUT):
        assert err[k] <= 0.01 * peak[k], f"U -> {o}: max error {err[k]:.3e} vs peak {peak[k]:.3e}"
    print(f"step of U by {dU} m/s: max error / peak = {np.max(err / peak):.2e}")
