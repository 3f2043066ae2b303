"""Closed-loop examples through FMPy (examples/control_tracking.py, examples/control_flutter.py):
the physical outcomes with stated tolerances.

Tracking (LQI + Kalman filter designed from `cargo xtask linearise`, commanding Ba and alpha):
the tip eta1 reaches each target within +-0.005 in at most 2.5 s (measured 1.2-1.4 s), follows
the step 0.15 -> 0.30, and a flow disturbance v 4 -> 4.5 moves it by less than 0.02 and for
less than 1.5 s (measured 0.008 and 0.5 s).

Flutter (supervisor reading critical_velocity and stability_margin): at v = 7 without field the
pipe flutters (the field-free v_cr is the paper's 6.37); with the chosen field the eta1
amplitude falls by at least a factor 1000 within 5 s (measured > 1e6) and is within 1 % of
the limit-cycle amplitude in at most 4 s (measured 1.5 s).

With a coil lag (the FMU's coil time-constant parameter when it has one, else the same lag
emulated between the steps): tracking with 0.2 s (designed with the lag in the model) still
settles within 2.5 s and the disturbance peak stays below 0.05 (measured 1.3-1.4 s, 0.033);
flutter suppression with 0.5 s still decays by 1000 within 5 s, within 1 % in 4 s (measured
1e6, 2.1 s).
"""

import math
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples"))
import control_flutter as cf  # noqa: E402
import control_tracking as ct  # noqa: E402
import magpipe_linear as ml  # noqa: E402


@pytest.fixture(scope="module")
def fmu(fmu_path):
    """The FMU path (conftest's fmu_path: fails when the FMU is not built)."""
    return fmu_path


@pytest.fixture(scope="module")
def lin(fmu):
    return ml.linearise(S=ct.S, **ct.OP)


def check_tracking(res, settle_max, disturb_peak_max, disturb_settle_max):
    ref_steps, disturbance = res["settling"][:-1], res["settling"][-1]
    for s in ref_steps:
        assert s["settling_time"] is not None and s["settling_time"] <= settle_max, s
    assert disturbance["peak_deviation"] < disturb_peak_max, disturbance
    assert disturbance["settling_time"] is not None and disturbance["settling_time"] <= disturb_settle_max, disturbance
    # Holds the last target: the last 2 s sit within 0.002 of it.
    tail = res["t"] >= res["t"][-1] - 2.0
    assert np.max(np.abs(res["eta1"][tail] - res["ref"][tail])) < 0.002
    # The commands stay inside the actuator limits.
    assert res["Ba"].min() >= 0.0 and res["Ba"].max() <= ct.BA_MAX
    assert np.abs(res["alpha"]).max() <= ct.ALPHA_MAX


def test_tracking_lqi(fmu, lin, tmp_path):
    res = ct.run(fmu, lin=lin)
    assert np.all(np.abs(res["poles"]) < 1) and np.all(np.abs(res["observer_poles"]) < 1)
    check_tracking(res, settle_max=2.5, disturb_peak_max=0.02, disturb_settle_max=1.5)
    # The targets differ from the uncontrolled equilibrium (0.22 at the design point): the loop works.
    assert abs(lin.y_s[1] - 0.15) > 0.05
    ct.plot(res, tmp_path / "tracking.png")
    assert (tmp_path / "tracking.png").stat().st_size > 10_000


def test_tracking_with_coil_lag(fmu, lin):
    res = ct.run(fmu, coil_tau=0.2, lin=lin, lag="auto")
    check_tracking(res, settle_max=2.5, disturb_peak_max=0.05, disturb_settle_max=1.5)


def check_flutter(res, decay_min, t1pct_max):
    # Without field the equilibrium at v = 7 is unstable and the pipe is in a limit cycle.
    assert res["vcr0"] == pytest.approx(6.37, abs=0.01)
    assert res["margin0"] > 0
    assert res["amp_before"] > 0.1
    # The controller's field makes it stable with margin ...
    choice = res["choices"][0][1]
    assert choice["critical_velocity"] >= 1.1 * cf.V and choice["stability_margin"] <= -cf.DECAY_MARGIN
    assert 0 < choice["Ba"] <= cf.BA_MAX
    # ... and the oscillation decays.
    assert res["decay_factor"] >= decay_min, res["decay_factor"]
    assert res["t_decay_1pct"] <= t1pct_max, res["t_decay_1pct"]
    # After the flow rises past that field's v_cr the supervisor picks again and the pipe stays
    # still.
    assert len(res["choices"]) == 2 and res["choices"][1][1]["critical_velocity"] >= 1.1 * cf.V_FLOW
    assert res["amp_end"] < 1e-3


def test_flutter_suppression(fmu, tmp_path):
    res = cf.run(fmu)
    check_flutter(res, decay_min=1e3, t1pct_max=4.0)
    cf.plot(res, tmp_path / "flutter.png")
    assert (tmp_path / "flutter.png").stat().st_size > 10_000


def test_flutter_suppression_with_coil_lag(fmu):
    res = cf.run(fmu, coil_tau=0.5, lag="auto")
    check_flutter(res, decay_min=1e3, t1pct_max=4.0)
