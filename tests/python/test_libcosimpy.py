"""A second importer: libcosim (through libcosimpy, times in integer nanoseconds) gives the
outputs FMPy gives for the same scene and communication steps."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import ALPHA

libcosimpy = pytest.importorskip("libcosimpy")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

OUT = ["eta1", "zeta1", "theta1", "tip_y", "critical_velocity", "stability_margin", "shape_y[10]"]


def test_libcosim_matches_fmpy(fmu_path, Ba10):
    log_output_level(CosimLogLevel.ERROR)
    step_ns, steps = 10_000_000, 500  # 0.01 s steps, 5 s (flutter growing from the straight pipe)
    start = {"v": 10.0, "Ba": Ba10, "alpha": ALPHA, "initial_perturbation": 1e-3}
    ex = CosimExecution.from_step_size(step_size=step_ns)
    index = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu_path, instance_name="pipe"))
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(index)}
    for name, x in start.items():
        assert ex.real_initial_value(index, refs[name], x)
    # libcosimpy lists no Enumeration variables (model, solver, initial_state keep their start
    # values there), so both runs start from the straight pipe with the perturbation.
    assert "initial_state" not in refs
    series = CosimObserver.create_time_series()
    assert ex.add_observer(observer=series)
    for name in OUT:
        series.start_time_series(index, refs[name], CosimVariableType.REAL)
    last = CosimObserver.create_last_value()
    assert ex.add_observer(observer=last)
    assert ex.simulate_until(target_time=steps * step_ns)
    cosim = dict(zip(OUT, last.last_real_values(index, [refs[n] for n in OUT])))

    fmpy = simulate_fmu(fmu_path, stop_time=steps * step_ns * 1e-9, output_interval=step_ns * 1e-9, start_values=start, output=OUT)
    assert abs(fmpy["time"][-1] - 5.0) < 1e-9
    for name in OUT:
        # libcosim's step sizes differ from FMPy's in the last bits (they are differences of
        # integer nanoseconds), so the two runs agree to rounding, not bit for bit.
        assert math.isclose(cosim[name], fmpy[name][-1], rel_tol=1e-7, abs_tol=1e-9), (name, cosim[name], fmpy[name][-1])
    # The run is not trivial: the tip moved through its flutter.
    assert np.ptp(fmpy["eta1"]) > 0.1

    # The time series agree along the way too (aligned by libcosim's integer time points).
    times_ns, _, samples = series.time_series_real_samples(index, refs["eta1"], from_step=1, sample_count=steps)
    assert len(samples) >= steps - 1
    rows = [int(round(t / step_ns)) for t in times_ns]
    assert np.allclose(np.array(samples), fmpy["eta1"][rows], rtol=1e-7, atol=1e-9)
