"""The coil lag (parameter coil_time_constant, s): the field the pipe feels follows Ba and alpha
as an exact first-order lag, so the tip answers a Ba step later than without a lag, and settles
to the same static equilibrium."""

import math

import numpy as np
from fmpy import simulate_fmu

ALPHA = math.pi / 3


def _run(fmu_path, Ba, tc, stop):
    # Ba steps from 0 to its value at t = 0 (start value; the pipe starts straight at rest).
    res = simulate_fmu(
        fmu_path,
        start_values={"v": 4.0, "Ba": Ba, "alpha": ALPHA, "coil_time_constant": tc},
        stop_time=stop,
        output_interval=0.05,
        output=["eta1"],
    )
    return res["time"], res["eta1"]


def test_tip_lags_a_field_step_and_settles_to_the_same_equilibrium(fmu_path, Ba10, T0):
    tc = 0.5  # s, about half the time scale T0
    t0, e0 = _run(fmu_path, Ba10, 0.0, 40.0)
    t1, e1 = _run(fmu_path, Ba10, tc, 40.0)
    assert np.array_equal(t0, t1)
    # Early on the lagged field is (1 - exp(-t/tc)) of its command: the tip has moved less.
    k = np.searchsorted(t0, 0.3)
    assert abs(e1[k]) < 0.5 * abs(e0[k]), (e0[k], e1[k])
    # The lagged response's first extremum comes later.
    assert np.argmax(np.abs(e1) > 0.5 * abs(e0[-1])) > np.argmax(np.abs(e0) > 0.5 * abs(e0[-1]))
    # Same equilibrium after 40 s (v = 4 < v_cr: damped).
    assert abs(e0[-1]) > 0.05
    assert abs(e1[-1] - e0[-1]) < 1e-3 * abs(e0[-1]) + 1e-6, (e0[-1], e1[-1])


def test_negative_coil_time_constant_is_rejected(fmu_path):
    import pytest
    with pytest.raises(Exception, match="fmi2SetReal|Error"):
        simulate_fmu(fmu_path, start_values={"coil_time_constant": -1.0}, stop_time=0.1)
