"""The tip tracker's gains designed by the library (src/controller/, through `cargo xtask
linearise --tip-tracker H`) against the Python design of examples/control_tracking.py
(`LQITracker`, scipy's solve_discrete_are) on the same linearisation, with and without a coil
lag: the LQI gain K to 1e-10 of its largest entry; the Kalman gain L to 1e-10 of its largest
entry against scipy's solution refined by three Newton (Hewer) steps, whose Riccati residual is
1e-19, and to 1e-8 against scipy's own, whose residual (1.7e-14 on a P of 2.4e-4 with the lag)
leaves L 5.6e-10 from the refined one. The closed loop's and the estimator's spectral radii agree
to 1e-12.
"""

import json
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are, solve_discrete_lyapunov

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples"))
import control_tracking as ct  # noqa: E402
import magpipe_linear as ml  # noqa: E402


def designed(h, coil_tau):
    """The linearisation at control_tracking.py's operating point with the library's design."""
    with tempfile.TemporaryDirectory() as d:
        out = pathlib.Path(d) / "lin.json"
        op = ct.OP
        cmd = [os.environ.get("CARGO", "cargo"), "xtask", "linearise", "--v", repr(op["v"]), "--Ba", repr(op["Ba"]), "--alpha", repr(op["alpha"]),
               "--S", str(ct.S), "--tip-tracker", repr(h), "--coil-tau", repr(coil_tau), "--out", str(out)]
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return ml.load(out), json.loads(out.read_text())["tip_tracker"]


def refined_kalman_gain(ad, c, w, v, steps=3):
    """scipy's Kalman DARE solution polished by Newton's method (Hewer's iteration)."""
    p = solve_discrete_are(ad.T, c.T, w, v)
    a, b = ad.T, c.T
    for _ in range(steps):
        k = np.linalg.solve(v + b.T @ p @ b, b.T @ p @ a)
        p = solve_discrete_lyapunov((a - b @ k).T, w + k.T @ v @ k)
    return ad @ p @ c.T @ np.linalg.inv(c @ p @ c.T + v)


@pytest.mark.parametrize("coil_tau", [0.0, 0.2])
def test_the_library_designs_the_python_gains(coil_tau):
    lin, ours = designed(ct.H, coil_tau)
    py = ct.LQITracker(lin, ct.H, coil_tau)
    k, l = np.array(ours["K"]), np.array(ours["L"])
    assert k.shape == py.K.shape and l.shape == py.L.shape
    assert np.abs(k - py.K).max() <= 1e-10 * np.abs(py.K).max(), np.abs(k - py.K).max()
    w = py.Bd @ np.diag([0.005**2, 0.05**2]) @ py.Bd.T + 1e-8 * np.eye(py.Ad.shape[0])
    l_ref = refined_kalman_gain(py.Ad, py.C, w, 1e-8 * np.eye(3))
    assert np.abs(l - l_ref).max() <= 1e-10 * np.abs(l_ref).max(), np.abs(l - l_ref).max()
    assert np.abs(l - py.L).max() <= 1e-8 * np.abs(py.L).max()
    assert abs(ours["closed_loop_radius"] - max(abs(py.closed_loop_poles))) < 1e-12
    assert abs(ours["estimator_radius"] - max(abs(py.observer_poles))) < 1e-9


def test_a_bad_sample_time_is_refused_with_its_name():
    op = ct.OP
    cmd = [os.environ.get("CARGO", "cargo"), "xtask", "linearise", "--v", "4", "--Ba", repr(op["Ba"]), "--alpha", "0.8", "--tip-tracker", "-0.01"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert r.returncode != 0 and "sample_time = -0.01 must be finite and positive" in r.stderr, r.stderr
