"""System simulation (examples/system_simulation.py): MagPipe.fmu driven by signal-source FMUs
(pump: v ramp 0 -> 10, coil: Ba ramp to P = 10, heading: alpha = pi/3) in an SSP system, run by
FMPy's SSP master and by libcosim.

Physical outcome: once v passes v_cr the pipe settles into the paper's limit cycle, eta1 in
[-0.54, 0.56] at v = 10 (Fig. 12a), to +-0.02 over the last 20 s, under both masters. The two
masters agree to 1e-8 until the flutter sets in (after it the onset's sensitivity to the
last-bit differences of their clocks shifts the phase, so there they are compared by range).
"""

import pathlib
import shutil
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples"))
import system_simulation as ss  # noqa: E402

pytest.importorskip("libcosimpy")


@pytest.fixture(scope="module")
def result(fmu_path, tmp_path_factory):
    if not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("no C compiler for the SignalSource FMU")
    return ss.run(fmu_path, tmp_path_factory.mktemp("system"))


def test_sources_reach_the_pipe(result):
    for name in ("fmpy", "libcosim"):
        r = result[name]
        # (FMPy's loop `while time < stop` on a summed float clock may take one step more.)
        assert ss.STOP - 1e-6 <= r["t"][-1] <= ss.STOP + ss.STEP + 1e-6
        # The pump's ramp ends at 10 at t = 22 s, the coil's field at P = 10 at 2 s.
        late = r["t"] > 23.0
        assert np.allclose(r["v"][late], 10.0) and np.allclose(r["Ba"][late] * ss.start_values(ss.default_fmu())["P_per_Ba"], 10.0)
        # The pipe's v_cr output at P = 10, alpha = pi/3 (S = 1): the paper's Fig. 5a, about 7.
        assert 6.8 < r["critical_velocity"][-1] < 7.3


def test_limit_cycle_is_the_papers(result):
    for name in ("fmpy", "libcosim"):
        lo, hi = result[name]["eta1_range"]
        assert lo == pytest.approx(-0.54, abs=0.02) and hi == pytest.approx(0.56, abs=0.02), (name, lo, hi)


def test_masters_agree(result):
    a, b = result["fmpy"], result["libcosim"]
    n = min(len(a["t"]), len(b["t"]))
    assert np.allclose(a["t"][:n], b["t"][:n], atol=1e-9)
    before = a["t"][:n] < 15.0  # v = 6.5 < v_cr: static deformation following the ramps
    assert np.max(np.abs(a["eta1"][:n][before] - b["eta1"][:n][before])) < 1e-8
    assert np.ptp(a["eta1"][:n][before]) > 0.1  # the field did bend the pipe meanwhile
    assert np.allclose(a["eta1_range"], b["eta1_range"], atol=2e-3)
