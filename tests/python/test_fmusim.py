"""The four FMUs through fmusim, the Modelica Association's reference importer (Reference-FMUs
v0.0.39), which stops at the first status other than OK (a warning included) and exits 1.

Scenes, in co-simulation and in Model Exchange (fmusim's CVODE at tolerance 1e-6), for
MagPipe.fmu, MagPipe3.fmu, MagPipePhysical.fmu and MagPipePhysical3.fmu (U and Ba from the
physical FMU's own pipe, by hand):

- the README's: v = 10 past v_cr, P = 10, alpha = pi/3, `initial_state = 1`, 200 s at 5 ms. It
  exits 0 with every row of its grid, finite, and the README's eta1 range -0.542 .. 0.559 over
  t > 150 s (co-simulation within 5e-4, CVODE within 1e-4 of co-simulation);
- strong fields at alpha = 150, 155, 160 and 205 degrees, v = 10, `initial_state = 1`, 20 s at
  10 ms: at the validated limit |P| = 20 every run exits 0 with every row; at P = 43, beyond it,
  the FMU's fmi2Warning at initialisation (the range message, docs/fmu.md "Validated ranges")
  stops fmusim with exit code 1 and no row after the header.

fmusim is target/fmusim/fmusim (`tests/fmusim/build.sh` builds it; MAGPIPE_FMUSIM overrides);
without it the tests are skipped, except in CI (MAGPIPE_DIST=1), where a missing fmusim fails.
"""

import csv
import math
import os
import pathlib
import subprocess

import pytest
from fmpy import read_model_description

from conftest import pipe_groups

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMUSIM = pathlib.Path(os.environ.get("MAGPIPE_FMUSIM", ROOT / "target" / "fmusim" / "fmusim"))
FMUS = {
    "MagPipe.fmu": pathlib.Path(os.environ.get("MAGPIPE_FMU", ROOT / "target" / "fmu" / "MagPipe.fmu")),
    "MagPipe3.fmu": pathlib.Path(os.environ.get("MAGPIPE_FMU3", ROOT / "target" / "fmu" / "MagPipe3.fmu")),
    "MagPipePhysical.fmu": pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU", ROOT / "target" / "fmu" / "MagPipePhysical.fmu")),
    "MagPipePhysical3.fmu": pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU3", ROOT / "target" / "fmu" / "MagPipePhysical3.fmu")),
}
README_ETA1 = (-0.542, 0.559)


@pytest.fixture(scope="module")
def fmusim():
    if not FMUSIM.is_file():
        why = f"{FMUSIM} is not built (tests/fmusim/build.sh builds it from Reference-FMUs v0.0.39)"
        if os.environ.get("MAGPIPE_DIST") == "1":
            pytest.fail(why)
        pytest.skip(why)
    return FMUSIM


def start_values(name, v, p, alpha):
    """The scene's start values in the FMU's own inputs: v and Ba = P / P_per_Ba for MagPipe,
    U = v U_per_v and Ba = P / P_per_Ba for MagPipePhysical (its pipe's groups by hand)."""
    md = read_model_description(str(FMUS[name]))
    start = {x.name: x.start for x in md.modelVariables}
    if "U" in start:
        pipe = {k: float(start[k]) for k in ("L", "outer_diameter", "inner_diameter", "matrix_youngs_modulus", "particle_volume_fraction",
                                               "matrix_density", "particle_density", "composite_remanence", "kelvin_voigt_coefficient",
                                               "fluid_density", "gravity")}
        g = pipe_groups(pipe)
        flow = {"U": v * g["U_per_v"]}
        ba = p / g["P_per_Ba"]
    else:
        flow = {"v": v}
        ba = p / float(start["P_per_Ba"])
    return {**flow, "Ba": ba, "alpha": alpha, "initial_state": 1, "initial_perturbation": 1e-3}


def run_fmusim(fmusim, tmp_path, name, interface, values, stop, interval):
    """fmusim's exit code, output and the rows of its CSV (header, numbers)."""
    out = tmp_path / f"{name}-{interface}.csv"
    cmd = [str(fmusim), "--interface-type", interface, "--stop-time", str(stop), "--output-interval", str(interval),
           "--output-file", str(out)]
    if interface == "me":
        cmd += ["--solver", "cvode", "--tolerance", "1e-6"]
    for k, x in values.items():
        cmd += ["--start-value", k, repr(x)]
    cmd.append(str(FMUS[name]))
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    rows = []
    if out.is_file():
        with open(out, newline="") as f:
            rows = list(csv.reader(f))
    return run, " ".join(cmd), rows


def simulate(fmusim, tmp_path, name, interface, values, stop, interval):
    run, cmd, rows = run_fmusim(fmusim, tmp_path, name, interface, values, stop, interval)
    assert run.returncode == 0, f"{cmd}: exit code {run.returncode}\n{run.stdout}\n{run.stderr}"
    # One column a variable; FMI 3.0's arrays (shape_x, ...) as their values in one cell.
    cells = [[[float(x) for x in c.split()] for c in r] for r in rows[1:]]
    assert all(math.isfinite(x) for r in cells for c in r for x in c), f"{name} {interface}: a value is not finite"
    header, data = rows[0], [[c[0] for c in r] for r in cells]
    count = round(stop / interval) + 1
    assert len(data) == count, f"{name} {interface}: {len(data)} rows, not {count}"
    assert math.isclose(data[-1][0], stop, abs_tol=1e-9)
    return header, data


def validated_p():
    """The validated |P| of MagPipe.fmu: its declared max of Ba times P_per_Ba (0.41432 T x 241.36)."""
    md = read_model_description(str(FMUS["MagPipe.fmu"]))
    by = {x.name: x for x in md.modelVariables}
    return round(float(by["Ba"].max) * float(by["P_per_Ba"].start))


def eta1_range(header, data, after):
    i = header.index("eta1")
    values = [r[i] for r in data if r[0] > after]
    return min(values), max(values)


@pytest.mark.parametrize("name", list(FMUS))
def test_the_readme_scene_runs_through_fmusim(fmusim, tmp_path, name):
    values = start_values(name, 10.0, 10.0, math.pi / 3)
    cs = eta1_range(*simulate(fmusim, tmp_path, name, "cs", values, 200.0, 0.005), 150.0)
    me = eta1_range(*simulate(fmusim, tmp_path, name, "me", values, 200.0, 0.005), 150.0)
    for got, want in zip(cs, README_ETA1):
        assert abs(got - want) < 5e-4, f"{name} co-simulation: eta1 in {cs}, README {README_ETA1}"
    for a, b in zip(me, cs):
        assert abs(a - b) < 1e-4, f"{name}: Model Exchange (CVODE) eta1 in {me}, co-simulation {cs}"


@pytest.mark.parametrize("name", list(FMUS))
@pytest.mark.parametrize("degrees", [150, 155, 160, 205])
def test_strong_fields_run_through_fmusim_up_to_the_validated_limit(fmusim, tmp_path, name, degrees):
    limit = validated_p()
    assert limit == 100
    # 20 mT on a small silicone pipe (P = 43) and the limit run through; beyond it fmusim stops
    # at the warning (it fails on any status above OK).
    for p in (43.0, 0.999 * limit, 1.2 * limit):
        values = start_values(name, 10.0, p, math.radians(degrees))
        for interface in ("cs", "me"):
            if p <= limit:
                header, data = simulate(fmusim, tmp_path, name, interface, values, 20.0, 0.01)
                assert all(abs(r[header.index("eta1")]) <= 1.0 for r in data)
                continue
            run, cmd, rows = run_fmusim(fmusim, tmp_path, name, interface, values, 20.0, 0.01)
            said = run.stdout + run.stderr
            assert run.returncode == 1 and len(rows) <= 1, f"{cmd}: exit code {run.returncode}, {len(rows)} rows\n{said}"
            words = "is outside the validated |Ba| <=" if "Physical" in name else "outside the validated |P| <= 100"
            assert words in said and "the results are computed but not verified there" in said, said
