"""The FMU says how accurate it is: error estimates as outputs, and target_accuracy choosing N
(src/accuracy.rs, docs/accuracy.md), against the same FMU at a converged N."""

import math

import pytest
from fmpy import simulate_fmu

SCENE = {"v": 3.0, "Ba": 10 / 241.358611401, "alpha": math.pi / 3, "initial_state": 1}
OUT = ["critical_velocity", "critical_velocity_error", "tip_y", "tip_error", "modes_used"]


def final(fmu_path, **start):
    r = simulate_fmu(fmu_path, stop_time=0.1, output_interval=0.1, start_values={**SCENE, **start}, output=OUT)
    return {k: r[k][-1] for k in OUT}


def test_error_outputs_bracket_the_error_against_n16(fmu_path):
    at3, at16 = final(fmu_path), final(fmu_path, N=16)
    assert at3["modes_used"] == 3 and at16["modes_used"] == 16
    true_v = abs(at3["critical_velocity"] - at16["critical_velocity"])
    true_tip = abs(at3["tip_y"] - at16["tip_y"])
    assert 1 / 3 <= at3["critical_velocity_error"] / true_v <= 3
    assert 1 / 3 <= at3["tip_error"] / true_tip <= 3
    # The estimate falls with N at least as (16/3)^2 (the fitted order is 3.1).
    assert at16["critical_velocity_error"] < at3["critical_velocity_error"] / (16 / 3) ** 2


def test_target_accuracy_chooses_n_and_meets_it(fmu_path):
    at16 = final(fmu_path, N=16)
    chosen = final(fmu_path, target_accuracy=1e-3)
    assert 4 <= chosen["modes_used"] <= 12
    assert abs(chosen["critical_velocity"] - at16["critical_velocity"]) <= 1e-3 * at16["critical_velocity"]
    assert abs(chosen["tip_y"] - at16["tip_y"]) <= 1e-3 * 0.47
    assert chosen["critical_velocity_error"] <= 1e-3 * chosen["critical_velocity"]


def test_target_accuracy_state_round_trip_in_another_instance(slave, T0):
    s = slave()
    s.init(target_accuracy=1e-3, v=3.0, alpha=1.0, initial_perturbation=0.05)
    n = s.fmu.getInteger([s.vr["modes_used"]])[0]
    assert n > 3
    for _ in range(5):
        s.step(0.05 * T0)
    blob, t = s.fmu.serializeFMUstate(s.fmu.getFMUstate()), s.time
    first = []
    for _ in range(10):
        s.step(0.05 * T0)
        first.append(s.get("eta1", "tip_error"))
    other = slave(name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    other.time = t
    again = []
    for _ in range(10):
        other.step(0.05 * T0)
        again.append(other.get("eta1", "tip_error"))
    assert first == again and other.fmu.getInteger([other.vr["modes_used"]])[0] == n
