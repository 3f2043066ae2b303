"""A system simulation: MagPipe.fmu coupled with signal-source FMUs in an SSP system, run by two
independent co-simulation masters, FMPy's `simulate_ssp` and libcosim (libcosimpy's
`CosimExecution.from_ssp_file`).

The system (system.ssp, written by this script):

    pump    (SignalSource.fmu)  y = flow v: 0, ramping to 10 over 20 s from t = 2 s   ->  pipe.v
    coil    (SignalSource.fmu)  y = field Ba: 0, ramping to P = 10 over 2 s           ->  pipe.Ba
    heading (SignalSource.fmu)  y = field angle alpha = pi/3                           ->  pipe.alpha
    pipe    (MagPipe.fmu)       S = 1; outputs eta1, zeta1, theta1, critical_velocity

SignalSource.fmu is a tiny FMI 2.0 co-simulation FMU written in C (examples/signal_source/),
compiled here with the system's C compiler against FMPy's FMI headers. Both masters step every
FMU with the same fixed communication step (Jacobi: outputs pass to inputs between steps); the
pipe flutters once v passes its v_cr (7.06 at P = 10, alpha = pi/3) and settles into the paper's
limit cycle (eta1 in [-0.54, 0.56] at v = 10, Fig. 12a).

    python examples/system_simulation.py [--fmu target/fmu/MagPipe.fmu] [--out docs/control_system.png]
"""

from __future__ import annotations

import argparse
import math
import pathlib
import shutil
import subprocess
import sys
import tempfile
import zipfile

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from magpipe_fmu import ROOT, default_fmu, start_values  # noqa: E402

SOURCE_GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
SOURCE_PARAMS = ("offset", "amplitude", "t_start", "t_ramp", "sine_amplitude", "sine_frequency")
STEP = 0.01  # s
STOP = 60.0  # s

SOURCE_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="SignalSource" guid="{guid}"
  description="y = offset + amplitude clamp((t - t_start)/t_ramp, 0, 1) + sine_amplitude sin(2 pi sine_frequency (t - t_start)) for t >= t_start"
  generationTool="magpipe examples/system_simulation.py" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="SignalSource" canHandleVariableCommunicationStepSize="true" canNotUseMemoryManagementFunctions="true"/>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="offset" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="amplitude" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="t_start" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real start="0" unit="s"/></ScalarVariable>
    <ScalarVariable name="t_ramp" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real start="0" unit="s"/></ScalarVariable>
    <ScalarVariable name="sine_amplitude" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="sine_frequency" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real start="0" unit="Hz"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_signal_source(out_dir: pathlib.Path) -> pathlib.Path:
    """Compile examples/signal_source/SignalSource.c into out_dir/SignalSource.fmu (linux64)."""
    import fmpy

    if not sys.platform.startswith("linux"):
        raise SystemExit("the SignalSource FMU is built for linux64 here")
    headers = pathlib.Path(fmpy.__file__).parent / "c-code"
    out_dir.mkdir(parents=True, exist_ok=True)
    build = pathlib.Path(tempfile.mkdtemp(prefix="signal-source-"))
    try:
        lib = build / "SignalSource.so"
        cc = shutil.which("cc") or shutil.which("gcc") or "cc"
        subprocess.run([cc, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-I", str(headers), str(HERE / "signal_source" / "SignalSource.c"),
                        "-o", str(lib), "-lm"], check=True)
        fmu = out_dir / "SignalSource.fmu"
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", SOURCE_MD.format(guid=SOURCE_GUID))
            z.write(lib, "binaries/linux64/SignalSource.so")
        return fmu
    finally:
        shutil.rmtree(build, ignore_errors=True)


def scenario(fmu: str) -> dict:
    """Parameters of every component (SI units of the FMUs: v dimensionless, Ba in T, alpha in rad)."""
    p_per_ba = start_values(fmu)["P_per_Ba"]
    return {
        "pump": dict(offset=0.0, amplitude=10.0, t_start=2.0, t_ramp=20.0),
        "coil": dict(offset=0.0, amplitude=10.0 / p_per_ba, t_start=0.0, t_ramp=2.0),
        "heading": dict(offset=math.pi / 3, amplitude=0.0),
        "pipe": dict(S=1),
    }


CONNECTIONS = [("pump", "y", "pipe", "v"), ("coil", "y", "pipe", "Ba"), ("heading", "y", "pipe", "alpha")]
PIPE_OUTPUTS = ("eta1", "zeta1", "theta1", "critical_velocity")


def _parameter_xml(name, value):
    if isinstance(value, bool):
        return f'<ssv:Parameter name="{name}"><ssv:Boolean value="{str(value).lower()}"/></ssv:Parameter>'
    if isinstance(value, int):
        return f'<ssv:Parameter name="{name}"><ssv:Integer value="{value}"/></ssv:Parameter>'
    return f'<ssv:Parameter name="{name}"><ssv:Real value="{value!r}"/></ssv:Parameter>'


def build_ssp(out_dir: pathlib.Path, magpipe: str, source: pathlib.Path, params: dict) -> pathlib.Path:
    """Write out_dir/system.ssp (SystemStructure.ssd + both FMUs as resources)."""
    comps = []
    for name, values in params.items():
        if name == "pipe":
            src = "resources/MagPipe.fmu"
            connectors = [f'<ssd:Connector name="{n}" kind="input"><ssc:Real/></ssd:Connector>' for n in ("v", "Ba", "alpha")]
            connectors += [f'<ssd:Connector name="{n}" kind="output"><ssc:Real/></ssd:Connector>' for n in PIPE_OUTPUTS]
        else:
            src = "resources/SignalSource.fmu"
            connectors = ['<ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>']
        binding = "".join(_parameter_xml(k, v) for k, v in values.items())
        comps.append(
            f'<ssd:Component name="{name}" source="{src}" type="application/x-fmu-sharedlibrary">'
            f'<ssd:Connectors>{"".join(connectors)}</ssd:Connectors>'
            f'<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="1.0" name="{name}"><ssv:Parameters>{binding}</ssv:Parameters></ssv:ParameterSet>'
            f'</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>'
        )
    conns = "".join(f'<ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>' for a, b, c, d in CONNECTIONS)
    ssd = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="MagPipeSystem">'
        f'<ssd:System name="plant"><ssd:Elements>{"".join(comps)}</ssd:Elements><ssd:Connections>{conns}</ssd:Connections></ssd:System>'
        f'<ssd:DefaultExperiment startTime="0" stopTime="{STOP!r}"/>'
        "</ssd:SystemStructureDescription>\n"
    )
    ssp = out_dir / "system.ssp"
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(magpipe, "resources/MagPipe.fmu")
        z.write(source, "resources/SignalSource.fmu")
    return ssp


def simulate_fmpy(ssp: pathlib.Path, params: dict, stop: float = STOP, step: float = STEP) -> dict:
    """FMPy's SSP master. It applies parameters passed as one ParameterSet named component.variable."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    ps = ParameterSet(name="scenario")
    for comp, values in params.items():
        for k, v in values.items():
            ps.parameters.append(Parameter(name=f"{comp}.{k}", type="Integer" if isinstance(v, int) else "Real", value=v))
    r = simulate_ssp(str(ssp), stop_time=stop, step_size=step, parameter_set=ps)
    # Row k holds the connectors after the step that started at time[k].
    t = r["time"] + step
    out = {"t": np.asarray(t)}
    for n in PIPE_OUTPUTS:
        out[n] = np.asarray(r[f"pipe.{n}"])
    out["v"] = np.asarray(r["pump.y"])
    out["Ba"] = np.asarray(r["coil.y"])
    return out


def simulate_libcosim(ssp: pathlib.Path, stop: float = STOP, step: float = STEP) -> dict:
    """libcosim's master on the same SSP (parameters from the SSD's parameter bindings)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(step * 1e9))
    steps = int(round(stop / step))
    ex = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=step_ns)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    pipe = index["pipe"]
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(pipe)}
    src_refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(index[n])}["y"] for n in ("pump", "coil")}
    series = CosimObserver.create_time_series(buffer_size=steps + 10)
    assert ex.add_observer(observer=series)
    for n in PIPE_OUTPUTS:
        series.start_time_series(pipe, refs[n], CosimVariableType.REAL)
    for n in ("pump", "coil"):
        series.start_time_series(index[n], src_refs[n], CosimVariableType.REAL)
    assert ex.simulate_until(target_time=steps * step_ns)
    out = {}
    for n in PIPE_OUTPUTS:
        times, _, samples = series.time_series_real_samples(pipe, refs[n], from_step=1, sample_count=steps)
        out[n] = np.asarray(samples)
        out["t"] = np.asarray(times) * 1e-9
    for n, key in (("pump", "v"), ("coil", "Ba")):
        _, _, samples = series.time_series_real_samples(index[n], src_refs[n], from_step=1, sample_count=steps)
        out[key] = np.asarray(samples)
    return out


def run(fmu: str | None = None, work: pathlib.Path | None = None, stop: float = STOP, masters=("fmpy", "libcosim")) -> dict:
    fmu = fmu or default_fmu()
    work = pathlib.Path(work or tempfile.mkdtemp(prefix="magpipe-system-"))
    source = build_signal_source(work)
    params = scenario(fmu)
    ssp = build_ssp(work, fmu, source, params)
    res = {"ssp": ssp}
    if "fmpy" in masters:
        res["fmpy"] = simulate_fmpy(ssp, params, stop)
    if "libcosim" in masters:
        res["libcosim"] = simulate_libcosim(ssp, stop)
    for name in masters:
        r = res[name]
        tail = r["t"] >= stop - 20.0
        r["eta1_range"] = (float(r["eta1"][tail].min()), float(r["eta1"][tail].max()))
    return res


def plot(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    styles = {"fmpy": dict(color="C0", lw=0.8), "libcosim": dict(color="C1", lw=0.8, ls="--")}
    for name in ("fmpy", "libcosim"):
        if name not in res:
            continue
        r = res[name]
        lo, hi = r["eta1_range"]
        ax[0].plot(r["t"], r["eta1"], label=f"eta1, {name} master (last 20 s: [{lo:.3f}, {hi:.3f}])", **styles[name])
    ax[0].axhline(-0.54, color="k", lw=0.5, ls=":")
    ax[0].axhline(0.56, color="k", lw=0.5, ls=":", label="paper Fig. 12a at v = 10: [-0.54, 0.56]")
    ax[0].set_ylabel("eta1")
    ax[0].legend(fontsize=7, loc="lower left")
    ax[0].set_title("System simulation (SSP): pump and coil FMUs drive MagPipe.fmu (S = 1, alpha = pi/3)", fontsize=10)
    r = res.get("fmpy") or res["libcosim"]
    ax[1].plot(r["t"], r["v"], "C2", label="pump: v")
    ax[1].plot(r["t"], r["critical_velocity"], "C4", label="pipe: critical_velocity")
    ax[1].plot(r["t"], 1e3 * r["Ba"] / 4.0, "C3", label="coil: Ba (mT) / 4")
    ax[1].legend(fontsize=7)
    ax[1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=default_fmu())
    ap.add_argument("--out", default=str(ROOT / "docs" / "control_system.png"))
    ap.add_argument("--work", default=str(ROOT / "out" / "system"), help="where SignalSource.fmu and system.ssp are written")
    args = ap.parse_args(argv)
    res = run(args.fmu, pathlib.Path(args.work))
    plot(res, args.out)
    for name in ("fmpy", "libcosim"):
        print(f"{name}: eta1 over the last 20 s in [{res[name]['eta1_range'][0]:.4f}, {res[name]['eta1_range'][1]:.4f}] (paper: [-0.54, 0.56])")
    a, b = res["fmpy"], res["libcosim"]
    n = min(len(a["eta1"]), len(b["eta1"]))
    print(f"max |eta1_fmpy - eta1_libcosim| = {np.max(np.abs(a['eta1'][:n] - b['eta1'][:n])):.3e}")
    print(f"wrote {res['ssp']} and {args.out}")


if __name__ == "__main__":
    main()
