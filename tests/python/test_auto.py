"""model = 4 (auto) through the FMU: the rung it runs in the Integer output active_model, each
switch in the log category logModelSwitch with its reason, the exact model's trace within
model_tolerance on a short mixed scene (a field sweep, a v ramp through v_cr, flutter), a state
saved inside an auto run restored bit for bit (also serialized into another instance), and bad
values of model_tolerance refused. The physics of the criterion: tests/physics_auto.rs."""

import math

import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

ERROR = 3
H = 0.1  # s, about 0.105 tau with the default T0
SWEEP, RAMP, FLUTTER = 300, 100, 100  # steps
ALPHA_END = 2 * math.pi / 3


def scene_inputs(k, Ba10):
    """(v, Ba, alpha) held over step k: 30 s of the field sweep to P = 10, alpha = 2 pi / 3 at
    v = 3, v ramped to 10 over 10 s (through v_cr = 5.59), 10 s at v = 10."""
    if k < SWEEP:
        x = k / SWEEP
        return 3.0, Ba10 * x, ALPHA_END * x
    if k < SWEEP + RAMP:
        return 3.0 + 7.0 * (k - SWEEP) / RAMP, Ba10, ALPHA_END
    return 10.0, Ba10, ALPHA_END


def run_scene(s, Ba10, steps, first=0, record=("tip_y", "tip_x")):
    out = []
    for k in range(first, first + steps):
        v, ba, alpha = scene_inputs(k, Ba10)
        s.set(v=v, Ba=ba, alpha=alpha)
        s.step(H)
        out.append((tuple(s.get(*record)), s.fmu.getInteger([s.vr["active_model"]])[0]))
    return out


def test_active_model_and_switch_log_follow_the_scene(slave, Ba10, start):
    L = start["L"]
    s = slave(logging_on=True)
    s.fmu.setDebugLogging(True, ["logModelSwitch"])
    s.init(model=4, v=3.0)
    assert s.fmu.getInteger([s.vr["active_model"]])[0] == 0  # before the first step: exact
    auto = run_scene(s, Ba10, SWEEP + RAMP + FLUTTER)
    rungs = [r for _, r in auto]
    assert set(rungs) <= {0, 2, 3}
    # The sweep on the quasistatic rung, the flutter on the exact model.
    assert rungs[: SWEEP].count(3) >= 0.95 * SWEEP, rungs[:SWEEP]
    assert all(r == 0 for r in rungs[-FLUTTER:])
    switches = [m for _, c, m in s.messages if c == "logModelSwitch"]
    assert switches and all("model auto switches from" in m for m in switches), s.text()[-2000:]
    assert any("to quasistatic" in m and "the inputs are slow" in m for m in switches), switches
    assert any("to exact" in m for m in switches), switches
    assert all(st == 0 for st, _, _ in s.messages), s.text()[-2000:]
    # The exact model's trace within model_tolerance (1e-3 L) up to the flutter onset.
    e = slave()
    e.init(model=0, v=3.0)
    exact = run_scene(e, Ba10, SWEEP + 30)
    gap = max(abs(a[0][0] - b[0][0]) for a, b in zip(auto, exact))
    assert gap <= 1e-3 * L, gap / L
    assert all(r == 0 for _, r in exact)


def test_a_state_saved_inside_an_auto_run_restores_bit_identically(slave, Ba10):
    s = slave()
    s.init(model=4, v=3.0)
    run_scene(s, Ba10, SWEEP + 20)
    state, t = s.fmu.getFMUstate(), s.time
    blob = s.fmu.serializeFMUstate(state)
    first = run_scene(s, Ba10, 60, first=SWEEP + 20, record=("tip_y", "tip_x", "eta1"))
    assert len({r for _, r in first}) >= 2, "the continuation switches rungs"
    s.fmu.setFMUstate(state)
    s.time = t
    again = run_scene(s, Ba10, 60, first=SWEEP + 20, record=("tip_y", "tip_x", "eta1"))
    assert again == first
    other = slave()
    other.init(model=4, v=3.0)
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    other.time = t
    assert run_scene(other, Ba10, 60, first=SWEEP + 20, record=("tip_y", "tip_x", "eta1")) == first


@pytest.mark.parametrize("bad", [0.0, -1e-3, 0.2, float("nan"), float("inf")])
def test_bad_model_tolerance_is_refused(slave, bad):
    s = slave()
    with pytest.raises(FMICallException) as e:
        s.set(model_tolerance=bad)
    assert e.value.status == ERROR
    assert "model_tolerance" in s.text()


def test_model_exchange_refuses_auto(fmu_path, capsys):
    with pytest.raises(Exception):
        simulate_fmu(fmu_path, fmi_type="ModelExchange", start_values={"model": 4}, stop_time=0.1, debug_logging=False,
                     logger=lambda *a: print(a[-1].decode() if isinstance(a[-1], bytes) else a[-1]))
    assert "the linear, quasistatic and auto rungs (2, 3, 4) are co-simulation only" in capsys.readouterr().out


def test_fmpy_simulation_with_auto_matches_exact(fmu_path, Ba10, start):
    # simulate_fmu with its default zero-order hold: a short field ramp, then held.
    common = dict(stop_time=20.0, output_interval=0.1, output=["tip_y", "active_model"])
    import numpy as np

    t = np.array([0.0, 15.0, 20.0])
    inputs = np.array(list(zip(t, [3.0] * 3, [0.0, Ba10, Ba10], [0.0, 1.0, 1.0])), dtype=[("time", float), ("v", float), ("Ba", float), ("alpha", float)])
    auto = simulate_fmu(fmu_path, start_values={"model": 4, "v": 3.0}, input=inputs, **common)
    exact = simulate_fmu(fmu_path, start_values={"model": 0, "v": 3.0}, input=inputs, **common)
    assert np.max(np.abs(auto["tip_y"] - exact["tip_y"])) <= 1e-3 * start["L"]
    assert np.count_nonzero(auto["active_model"] == 3) > 0.8 * len(auto)
    assert np.all(exact["active_model"] == 0)
