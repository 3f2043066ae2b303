"""The distribution FMU, target/dist/MagPipe.fmu of `cargo xtask dist`: accepted by FMPy and by the
FMI 2.0 XSD, its layout and documentation, and its linux64 binary (linked by zig against glibc
2.17, stripped) simulating through FMPy exactly as the regular FMU does.

`cargo xtask test` passes its path in MAGPIPE_DIST_FMU when it built it, or the reason it did not in
MAGPIPE_DIST_SKIPPED (then these tests are skipped with that reason). The binaries' exports, glibc
versions and the runs under wine and qemu are checked by `cargo xtask dist` itself.
"""

import html.parser
import math
import os
import pathlib
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu, supported_platforms
from fmpy.validation import validate_fmu
from lxml import etree

ROOT = pathlib.Path(__file__).resolve().parents[2]
DIST = os.environ.get("MAGPIPE_DIST_FMU")
if DIST is None and not os.environ.get("MAGPIPE_DIST_SKIPPED") and (ROOT / "target" / "dist" / "MagPipe.fmu").is_file():
    DIST = str(ROOT / "target" / "dist" / "MagPipe.fmu")

pytestmark = pytest.mark.skipif(
    DIST is None,
    reason="no distribution FMU: " + os.environ.get("MAGPIPE_DIST_SKIPPED", "MAGPIPE_DIST_FMU is not set and target/dist/MagPipe.fmu is missing (cargo xtask dist)"),
)

BINARIES = ["binaries/linux64/MagPipe.so", "binaries/win64/MagPipe.dll", "binaries/aarch64-linux/MagPipe.so"]
XSD = pathlib.Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"


def member(name):
    with zipfile.ZipFile(DIST) as z:
        return z.read(name)


def test_fmpy_validation_reports_no_problem():
    assert validate_fmu(DIST) == []


def test_fmi2_schema_accepts_the_model_description():
    schema = etree.XMLSchema(etree.parse(str(XSD)))
    xml = etree.fromstring(member("modelDescription.xml"))
    schema.assertValid(xml)
    # The schema does reject a broken description: without its guid, or with a misspelt element.
    no_guid = etree.fromstring(member("modelDescription.xml"))
    del no_guid.attrib["guid"]
    assert not schema.validate(no_guid)
    typo = etree.fromstring(member("modelDescription.xml"))
    typo.find("ModelVariables").tag = "ModelVariable"
    assert not schema.validate(typo)


def test_layout_and_platforms(fmu_path):
    names = set(zipfile.ZipFile(DIST).namelist())
    for name in BINARIES + ["modelDescription.xml", "documentation/index.html", "documentation/licenses/license.txt",
                            "documentation/licenses/LICENSE-MIT.txt", "documentation/licenses/LICENSE-APACHE.txt"]:
        assert name in names, name
    # Nothing else in binaries/ (no test stand-ins such as the wine bcryptprimitives.dll).
    assert {n for n in names if n.startswith("binaries/") and not n.endswith("/")} == set(BINARIES)
    # FMPy recognises the FMI 2.0 folders; aarch64-linux is FMI 3.0's name, which it does not list for FMI 2.0.
    assert set(supported_platforms(DIST)) == {"linux64", "win64"}
    # The same model description as the regular FMU's (one expansion of the template).
    assert member("modelDescription.xml") == zipfile.ZipFile(fmu_path).read("modelDescription.xml")
    sizes = {i.filename: i.file_size for i in zipfile.ZipFile(DIST).infolist()}
    assert all(0 < sizes[b] < 3_000_000 for b in BINARIES), sizes  # the bound of xtask/src/dist.rs (MAX_LIBRARY_BYTES)


class _Html(html.parser.HTMLParser):
    """Collects the text and checks that every opened element (but the void ones) is closed."""

    VOID = {"meta", "br", "hr", "img", "link", "input"}

    def __init__(self):
        super().__init__()
        self.stack, self.text, self.links = [], [], 0

    def handle_starttag(self, tag, attrs):
        self.links += any(k == "href" for k, _ in attrs)
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (tag, self.stack[-3:])
        self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def test_documentation_and_licences():
    page = _Html()
    page.feed(member("documentation/index.html").decode("utf-8"))
    page.close()
    assert page.stack == [] and page.links == 0
    text = " ".join(page.text)
    md = read_model_description(DIST)
    for v in md.modelVariables:
        assert v.name in text, v.name
    for unit in md.unitDefinitions:
        assert unit.name in text, unit.name
    for phrase in ["co-simulation", "Model Exchange", "Validated input ranges", "glibc 2.17", "binaries/aarch64-linux", "MIT OR Apache-2.0"]:
        assert phrase in text, phrase
    mit = member("documentation/licenses/LICENSE-MIT.txt").decode()
    apache = member("documentation/licenses/LICENSE-APACHE.txt").decode()
    assert "Permission is hereby granted, free of charge" in mit
    assert "Apache License" in apache and "Version 2.0, January 2004" in apache and "END OF TERMS AND CONDITIONS" in apache
    assert mit == (ROOT / "LICENSE-MIT").read_text() and apache == (ROOT / "LICENSE-APACHE").read_text()
    choice = member("documentation/licenses/license.txt").decode()
    assert "MIT OR Apache-2.0" in choice and "nalgebra" in choice
    names = zipfile.ZipFile(DIST).namelist()
    # Each crate listed in license.txt has its licence files in third-party/.
    for line in choice.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[1][0].isdigit() and parts[1].endswith(":"):
            folder = f"documentation/licenses/third-party/{parts[0]}-{parts[1][:-1]}/"
            assert any(n.startswith(folder) for n in names), folder


def test_linux64_binary_simulates_like_the_regular_fmu(fmu_path):
    """The README's limit cycle (P = 10, alpha = pi/3, v = 10 from a perturbed equilibrium) through
    FMPy: the zig-linked, stripped linux64 binary gives the regular release build's numbers."""
    ppb = float(next(v.start for v in read_model_description(DIST).modelVariables if v.name == "P_per_Ba"))
    start = {"v": 10.0, "Ba": 10.0 / ppb, "alpha": math.pi / 3, "initial_state": 1, "initial_perturbation": 1e-3}
    runs = [simulate_fmu(f, stop_time=20.0, output_interval=0.01, start_values=start, output=["eta1", "zeta1"]) for f in (DIST, fmu_path)]
    dist, regular = runs
    assert len(dist) == len(regular) == 2001
    for name in ("eta1", "zeta1"):
        assert np.max(np.abs(dist[name] - regular[name])) <= 1e-9, name
    late = dist["eta1"][dist["time"] > 10.0]
    assert -0.56 < late.min() < -0.52 and 0.54 < late.max() < 0.58


def test_fmi3_distribution_fmu_has_the_same_binaries_and_simulates(fmu_path):
    """target/dist/MagPipe3.fmu: the same three libraries in the FMI 3.0 platform folders, a
    description FMPy and the FMI 3.0 XSD accept, and the regular FMU's trace on x86-64 Linux."""
    dist3 = str(pathlib.Path(DIST).with_name("MagPipe3.fmu"))
    assert validate_fmu(dist3) == []
    with zipfile.ZipFile(dist3) as z3, zipfile.ZipFile(DIST) as z2:
        for fmi2_name, fmi3_name in zip(BINARIES, ["binaries/x86_64-linux/MagPipe3.so", "binaries/x86_64-windows/MagPipe3.dll", "binaries/aarch64-linux/MagPipe3.so"]):
            assert z3.read(fmi3_name) == z2.read(fmi2_name), fmi3_name
        assert read_model_description(dist3).fmiVersion == "3.0"
    start = {"v": 8.0, "initial_perturbation": 0.01}
    r3 = simulate_fmu(dist3, stop_time=10.0, output_interval=0.05, start_values=start, output=["eta1"])
    r2 = simulate_fmu(fmu_path, stop_time=10.0, output_interval=0.05, start_values=start, output=["eta1"])
    assert np.max(np.abs(r3["eta1"] - r2["eta1"])) <= 1e-9


def test_physical_distribution_fmus_have_the_same_binaries_and_simulate():
    """target/dist/MagPipePhysical.fmu and MagPipePhysical3.fmu: the same three libraries under
    MagPipePhysical's identifiers, MagPipePhysical's descriptions (those of `cargo xtask fmu
    --physical`), its index page, and the regular MagPipePhysical.fmu's trace on x86-64 Linux."""
    regular = pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU", ROOT / "target" / "fmu" / "MagPipePhysical.fmu"))
    dist = pathlib.Path(DIST)
    names = {
        "MagPipePhysical.fmu": ["binaries/linux64/MagPipePhysical.so", "binaries/win64/MagPipePhysical.dll", "binaries/aarch64-linux/MagPipePhysical.so"],
        "MagPipePhysical3.fmu": ["binaries/x86_64-linux/MagPipePhysical3.so", "binaries/x86_64-windows/MagPipePhysical3.dll", "binaries/aarch64-linux/MagPipePhysical3.so"],
    }
    for fmu, binaries in names.items():
        path = str(dist.with_name(fmu))
        assert validate_fmu(path) == [], fmu
        with zipfile.ZipFile(path) as z, zipfile.ZipFile(DIST) as z2:
            for name, magpipe in zip(binaries, BINARIES):
                assert z.read(name) == z2.read(magpipe), name
            assert {n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")} == set(binaries)
            page = z.read("documentation/index.html").decode()
            assert "<b>MagPipePhysical</b>" in page and "<code>U_per_v</code>" in page
    with zipfile.ZipFile(dist.with_name("MagPipePhysical.fmu")) as z, zipfile.ZipFile(regular) as r:
        assert z.read("modelDescription.xml") == r.read("modelDescription.xml")
    start = {"U": 10.0, "initial_perturbation": 0.01}
    runs = [simulate_fmu(str(f), stop_time=5.0, output_interval=0.05, start_values=start, output=["eta1", "v"])
            for f in (dist.with_name("MagPipePhysical.fmu"), regular)]
    assert np.max(np.abs(runs[0]["eta1"] - runs[1]["eta1"])) <= 1e-9
    assert np.array_equal(runs[0]["v"], runs[1]["v"])
