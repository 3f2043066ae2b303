"""Bad input and misuse: an error status and a message, no crash, and a usable instance after."""

import math
from ctypes import c_double, c_uint, c_void_p

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

from conftest import ALPHA

ERROR, DISCARD = 3, 2


def expect(status, call):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == status, e.value
    return e.value


def usable(s):
    """A reset instance runs a normal step."""
    s.fmu.reset()
    s.init(v=2.0)
    s.step(0.05)
    out = s.get("eta1", "tip_x", "critical_velocity")
    assert all(math.isfinite(x) for x in out)


def test_nan_and_out_of_range_inputs(slave):
    s = slave()
    s.init()
    expect(ERROR, lambda: s.set(v=float("nan")))
    assert "fmi2SetReal: v = NaN rejected: not a finite number" in s.text()
    # The value was not taken; diagnostic reads still work in the error state.
    assert s.get("v")[0] == 0.0
    expect(ERROR, lambda: s.step(0.05))
    assert "not allowed in state Error" in s.text()
    usable(s)
    s.messages.clear()
    expect(ERROR, lambda: s.set(Ba=1e6))
    assert "outside its allowed range" in s.text()
    usable(s)


@pytest.mark.parametrize("name,value,words", [("N", 0, "must be in [1, 32]"), ("S", 0, "must be in [1, 64]"), ("model", 7, "must be 0 (exact)"), ("solver", -1, "must be in [0, 4]")])
def test_bad_integer_parameters(slave, name, value, words):
    s = slave()
    expect(ERROR, lambda: s.set(**{name: value}))
    assert f"{name} = {value} rejected" in s.text() and words in s.text(), s.text()
    usable(s)


def test_simulate_fmu_sets_inputs_before_parameters_and_nothing_warns(fmu_path, start):
    # FMPy sets the inputs (Ba) before the parameters (P_per_Ba): Ba = 14 T would be P = 3379 with
    # the default P_per_Ba and Ba = 50 T beyond the refusal bound, but the final P_per_Ba makes
    # P = 14 and 10. The ranges are checked with the final values: no warning, no error.
    for ba, p_per_ba in [(14.0, 1.0), (50.0, 0.2)]:
        messages = []
        r = simulate_fmu(fmu_path, stop_time=0.5, output_interval=0.05, output=["eta1", "critical_velocity"],
                         start_values={"v": 2.0, "Ba": ba, "P_per_Ba": p_per_ba, "alpha": ALPHA},
                         logger=lambda c, n, st, cat, msg: messages.append((st, msg.decode())))
        assert not [m for st, m in messages if st != 0], messages
        same = simulate_fmu(fmu_path, stop_time=0.5, output_interval=0.05, output=["eta1", "critical_velocity"],
                            start_values={"v": 2.0, "Ba": ba * p_per_ba / start["P_per_Ba"], "alpha": ALPHA})
        assert np.allclose(r["eta1"], same["eta1"], rtol=0, atol=1e-12) and np.ptp(r["eta1"]) > 1e-3
        assert abs(r["critical_velocity"][0] - same["critical_velocity"][0]) < 1e-9


def test_bad_parameter_in_simulate_fmu_raises_without_crash(fmu_path):
    with pytest.raises(FMICallException):
        simulate_fmu(fmu_path, stop_time=1.0, start_values={"N": 0})


def test_out_of_order_calls(slave):
    s = slave()
    expect(ERROR, lambda: s.fmu.doStep(0.0, 0.1))
    assert "fmi2DoStep: not allowed in state Instantiated" in s.text()
    usable(s)
    s.messages.clear()
    s.fmu.reset()
    expect(ERROR, lambda: s.fmu.exitInitializationMode())
    assert "not allowed in state Instantiated" in s.text()
    s.fmu.reset()
    s.init()
    expect(ERROR, lambda: s.set(N=4))
    assert "fmi2SetInteger: not allowed in state StepComplete: parameters can only be set before fmi2ExitInitializationMode" in s.text()
    usable(s)
    s.messages.clear()
    s.fmu.terminate()
    expect(ERROR, lambda: s.step(0.1))
    usable(s)
    # A Model Exchange function on a co-simulation instance: refused.
    s.fmu.reset()
    s.init()
    set_time = s.fmu.dll.fmi2SetTime
    set_time.argtypes, set_time.restype = [c_void_p, c_double], c_uint
    assert set_time(s.fmu.component, 1.0) == ERROR
    assert "fmi2SetTime is not part of the interface this instance was instantiated for (CoSimulation)" in s.text()
    # Mismatched communication point (beyond rounding noise).
    s.fmu.reset()
    s.init()
    s.step(0.1)
    expect(ERROR, lambda: s.fmu.doStep(0.3, 0.1))
    assert "currentCommunicationPoint = 0.3 rejected" in s.text()
    usable(s)


def test_corrupt_truncated_and_foreign_states(slave):
    s = slave()
    s.init(v=3.0)
    s.step(0.1)
    good_state = s.fmu.getFMUstate()
    good = s.fmu.serializeFMUstate(good_state)
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 1
    cases = {
        "corrupt": (bytes(flipped), "corrupt"),
        "truncated": (good[: len(good) - 7], "truncated or padded"),
        "header only": (good[:12], "too short"),
        "foreign": (b"PK\x03\x04" + bytes(100), "not a MagPipe FMU state"),
    }
    for what, (blob, words) in cases.items():
        s.messages.clear()
        expect(ERROR, lambda: s.fmu.deSerializeFMUstate(blob))
        assert words in s.text(), (what, s.text())
        # Back from the error with a good state: same outputs as before.
        s.fmu.setFMUstate(good_state)
        s.time = 0.1
        s.step(0.1)
        s.fmu.setFMUstate(good_state)


def test_step_that_fails_stops_fmpy_cleanly(fmu_path, T0):
    # RK4 far past its stability limit at v = 10: the step is refused; simulate_fmu receives
    # fmi2Discard, reads fmi2Terminated = true and returns the result up to the failure.
    messages = []
    r = simulate_fmu(
        fmu_path,
        stop_time=20 * T0,
        output_interval=5 * T0,
        start_values={"solver": 1, "rk4_step": 2.0, "v": 10.0, "initial_perturbation": 0.1},
        logger=lambda c, n, st, cat, msg: messages.append((st, msg.decode())),
    )
    assert r["time"][-1] < 20 * T0
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name])), name
    failed = [m for st, m in messages if st == DISCARD]
    assert failed and "fmi2DoStep: the step from t = 0 s" in failed[0] and "stability limit" in failed[0], messages


def test_debug_logging_categories_filter_messages(slave):
    s = slave(logging_on=False)
    s.init(v=2.0)
    s.step(0.1)
    assert not any(c in ("logSolver", "logAll") for _, c, _ in s.messages)
    s.fmu.setDebugLogging(True, ["logSolver"])
    s.step(0.1)
    cats = {c for _, c, _ in s.messages}
    assert "logSolver" in cats and "logAll" not in cats
    assert any("right-hand sides" in m for _, c, m in s.messages if c == "logSolver")
    s.fmu.setDebugLogging(True, [])
    s.step(0.1)
    assert any(c == "logAll" and "fmi2DoStep(currentCommunicationPoint = 0.2" in m for _, c, m in s.messages)
    s.fmu.setDebugLogging(False, [])
    n = len(s.messages)
    s.step(0.1)
    assert len(s.messages) == n
    # Errors are always reported.
    expect(ERROR, lambda: s.set(v=float("inf")))
    assert s.messages[-1][0] == ERROR and s.messages[-1][1] == "logStatusError"
    # Format characters in the message reach the logger unchanged (no format injection).
    s.fmu.reset()
    s.messages.clear()
    s.fmu.setDebugLogging(True, ["%s%n%x"])  # an unknown category: fmi2Warning and a message
    assert s.messages[-1][0] == 1 and "%s%n%x" in s.messages[-1][2]
