"""valgrind memcheck over a full FMPy session with MagPipe.fmu.

tests/python/memcheck_fmpy.py (co-simulation and Model Exchange through simulate_fmu, FMU states,
error paths, fmi2Reset, a discarded step) runs in this venv's Python under
`valgrind --leak-check=full` with PYTHONMALLOC=malloc. Python, numpy, lxml and FMPy's CVODE have
their own leaks and uninitialised reads, so only the errors and definite or indirect leaks with a
frame in the FMU's library (binaries/linux64/MagPipe.so, whose debug info valgrind keeps after
FMPy unloads it) are counted, and there must be none. Skipped when valgrind is not installed
(.ci/run installs it). About 35 s, including a positive control: an instance the driver loses
on purpose must be found, so that the test can fail (an injected leak in fmi2Instantiate was found
the same way, see docs/hardening.md).
"""

import os
import pathlib
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

DRIVER = pathlib.Path(__file__).with_name("memcheck_fmpy.py")
LIBRARY = "MagPipe.so"
COUNTED = {"Leak_DefinitelyLost", "Leak_IndirectlyLost"}


def memcheck(fmu_path, xml_file, *args):
    """Run the driver under valgrind; return (its output, the errors that touch the FMU)."""
    cmd = [
        "valgrind",
        "--leak-check=full",
        "--show-leak-kinds=definite,indirect",
        "--errors-for-leak-kinds=definite,indirect",
        "--keep-debuginfo=yes",
        "--num-callers=40",
        "--xml=yes",
        f"--xml-file={xml_file}",
        sys.executable,
        str(DRIVER),
        fmu_path,
        *args,
    ]
    env = dict(os.environ, PYTHONMALLOC="malloc")
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    output = run.stdout + run.stderr
    assert run.returncode == 0, f"the FMPy session failed under valgrind:\n{output[-4000:]}"
    ours = []
    for error in ET.parse(xml_file).getroot().iter("error"):
        kind = error.findtext("kind")
        frames = [(f.findtext("fn") or "?", f.findtext("obj") or "?") for f in error.iter("frame")]
        leak = kind.startswith("Leak_")
        if (kind in COUNTED or not leak) and any(obj.endswith(LIBRARY) for _, obj in frames):
            ours.append((kind, frames))
    return output, ours


NO_VALGRIND = pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed (.ci/run installs it)")


@NO_VALGRIND
def test_a_lost_instance_is_found_and_attributed_to_the_fmu(fmu_path, tmp_path):
    output, ours = memcheck(fmu_path, tmp_path / "control.xml", "--lose-an-instance")
    assert "lost one instance" in output, output[-4000:]
    lost = [frames for kind, frames in ours if kind == "Leak_DefinitelyLost"]
    assert any(any(fn == "fmi2Instantiate" for fn, _ in frames) for frames in lost), ours


@NO_VALGRIND
def test_fmpy_session_under_valgrind_has_no_errors_or_leaks_in_the_fmu(fmu_path, tmp_path):
    output, ours = memcheck(fmu_path, tmp_path / "memcheck.xml")
    # The session ran to its end (each part prints one line).
    for part in ("co-simulation: 301 rows", "model exchange:", "by hand:"):
        assert part in output, output[-4000:]
    assert ours == [], "valgrind found errors or leaks in the FMU:\n" + "\n".join(f"{k}: {fr[:12]}" for k, fr in ours)
