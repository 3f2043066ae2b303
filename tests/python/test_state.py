"""FMU states: a restored run continues bit-identically, in the same process and in another."""

import subprocess
import sys
import textwrap

import numpy as np
from fmpy import simulate_fmu

from conftest import ALPHA

OUT = ["zeta1", "eta1", "theta1", "tip_x", "tip_y", "critical_velocity", "stability_margin"] + [f"shape_y[{k}]" for k in range(21)]


def flutter(s, Ba10, S=1):
    s.init(v=10.0, Ba=Ba10, alpha=ALPHA, S=S, initial_state=1, initial_perturbation=1e-3)


def run(s, n, h, jump_at=None):
    rows = []
    for k in range(n):
        if k == jump_at:
            s.set(v=8.5)
        s.step(h)
        rows.append(s.get(*OUT))
    return np.array(rows)


def test_get_set_state_mid_run_continues_bit_identically(slave, T0, Ba10):
    h = 0.01 * T0
    s = slave()
    flutter(s, Ba10, S=2)
    run(s, 500, h)
    state, t = s.fmu.getFMUstate(), s.time
    first = run(s, 400, h, jump_at=150)
    s.fmu.setFMUstate(state)
    s.time = t
    again = run(s, 400, h, jump_at=150)
    assert first.tobytes() == again.tobytes()
    # ... and a second instance that never ran continues the same way from that state.
    other = slave(name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(s.fmu.serializeFMUstate(state)))
    other.time = t
    assert run(other, 400, h, jump_at=150).tobytes() == first.tobytes()
    s.fmu.freeFMUstate(state)


def test_state_serialized_in_one_process_is_restored_in_another(slave, fmu_path, T0, Ba10, tmp_path):
    # Process 1 (this one): run to t1, serialize, then continue with simulate_fmu from the same
    # state. Process 2 (a fresh interpreter): simulate_fmu restores the bytes and continues.
    h = 0.01 * T0
    s = slave()
    flutter(s, Ba10)
    run(s, 1000, h)
    t1 = s.time
    blob = s.fmu.serializeFMUstate(s.fmu.getFMUstate())
    (tmp_path / "state.bin").write_bytes(blob)
    t2 = t1 + 300 * h
    kw = dict(start_time=t1, stop_time=t2, output_interval=h, output=OUT)
    here = simulate_fmu(fmu_path, fmu_state=blob, **kw)
    script = textwrap.dedent(
        f"""
        import numpy as np, pathlib
        from fmpy import simulate_fmu
        blob = pathlib.Path({str(tmp_path / 'state.bin')!r}).read_bytes()
        r = simulate_fmu({fmu_path!r}, fmu_state=blob, start_time={t1!r}, stop_time={t2!r}, output_interval={h!r}, output={OUT!r})
        np.save({str(tmp_path / 'other.npy')!r}, r)
        """
    )
    subprocess.run([sys.executable, "-c", script], check=True)
    there = np.load(tmp_path / "other.npy")
    assert len(here) == len(there) == 301
    for name in OUT:
        assert here[name].tobytes() == there[name].tobytes(), name
    # And it is the continuation of the run that produced it (not a fresh start).
    s.step(h)
    assert s.get("eta1")[0] == here["eta1"][1]
