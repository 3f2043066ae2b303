"""Sweeps on Dask distributed (examples/sweeps.py): a LocalCluster with 2 worker processes, each
task loading the FMU on its worker, returns exactly the serial sweep's results; and those
results are the paper's (v_cr = 6.37 without field; eta1 in [-0.54, 0.56] at v = 10 for S = 1,
P = 10, alpha = pi/3, to +-0.02)."""

import math
import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples"))
import sweeps  # noqa: E402

pytest.importorskip("dask.distributed")

BIF = sweeps.bifurcation_tasks(1, [5.0, 8.0, 10.0], t_transient=60.0, t_record=10.0)
VCR = [dict(S=1, alpha=0.0, P=[0.0, 5.0, 10.0]), dict(S=2, alpha=math.pi / 3, P=[0.0, 10.0])]


@pytest.fixture(scope="module")
def fmu(fmu_path):
    """The FMU path (conftest's fmu_path: fails when the FMU is not built)."""
    return fmu_path


@pytest.fixture(scope="module")
def serial(fmu):
    with sweeps.Sweep("serial", fmu=fmu, progress=False) as sw:
        return sw.map(sweeps.bifurcation_task, BIF), sw.map(sweeps.vcr_task, VCR)


def test_dask_local_cluster_equals_serial(fmu, serial):
    with sweeps.Sweep("dask", workers=2, fmu=fmu, progress=False) as sw:
        assert len(sw.client.scheduler_info()["workers"]) == 2
        dask = sw.map(sweeps.bifurcation_task, BIF), sw.map(sweeps.vcr_task, VCR)
        # The tasks ran on the workers' own copies of the FMU, not on this process's file.
        paths = sw.client.run(lambda: sorted(p.name for p in pathlib.Path(sweeps.tempfile.gettempdir()).glob("magpipe-*.fmu")))
        assert len(paths) >= 1 and all(p for p in paths.values())
    assert dask == serial


def test_sweep_results_are_the_papers(serial):
    bif, vcr = serial
    assert vcr[0]["v_cr"][0] == pytest.approx(6.37, abs=0.01)
    assert vcr[1]["v_cr"][0] == pytest.approx(6.37, abs=0.01)
    # S = 1, alpha = 0: the field along the pipe axis pulls it straight and raises v_cr.
    assert vcr[0]["v_cr"][0] < vcr[0]["v_cr"][1] < vcr[0]["v_cr"][2]
    stable, past, ten = bif
    assert stable["stable"] and stable["range"]["eta1"][0] == stable["range"]["eta1"][1]
    assert not past["stable"] and not ten["stable"]
    lo, hi = ten["range"]["eta1"]
    assert lo == pytest.approx(-0.54, abs=0.02) and hi == pytest.approx(0.56, abs=0.02)


def test_figures_script_smoke(fmu, tmp_path):
    """examples/figures.py (what `cargo xtask figures` runs) on a coarse grid, serially: Fig. 5
    starts at the paper's field-free v_cr and Fig. 8's PNG is written."""
    import json

    import figures

    figures.main(["--fmu", fmu, "--serial", "--only", "fig05,fig08", "--dP", "7.5", "--out", str(tmp_path)])
    numbers = json.loads((tmp_path / "numbers.json").read_text())
    assert numbers["fig05"]["v_cr_P0"] == pytest.approx(6.37, abs=0.01)
    # S = 1, P = 15: v_cr falls as alpha goes from 0 to pi (the paper's Sect. 3.1.2).
    at = numbers["fig05"]["S1_P_max"]
    assert at["P"] == 15.0 and at["0"] > at["π/3"] > at["2π/3"] > at["π"]
    assert (tmp_path / "fig05_vcr_vs_P.png").stat().st_size > 10_000
    assert (tmp_path / "fig08_static_shapes_S.png").stat().st_size > 10_000
