"""The cost of a system simulation against its communication step, through FMPy: the scenes of
examples/communication_steps.rs (20 tau; h = 0.5, 0.05, 0.005, 0.001 tau; N = 3, 6, 10; FMU
defaults), stepped by a plain FMPy loop (fmi2SetReal / fmi2SetRealInputDerivatives, fmi2DoStep,
fmi2GetReal of eta1 at every step), as a master does. Prints a Markdown table (CPU time of the
process, best of 3 runs below 2 s; ratios to the h = 0.5 tau run of the same scene and N, in
this process, also with FMPy's own per-call cost, measured on the pipe at rest, taken off) and, given the Rust figures (`--rust out/communication_steps.json`, written by
`cargo run --release --example communication_steps -- --json ...`), draws both in one chart.

    python examples/bench_communication_fmpy.py [--fmu F] [--rust J] [--out docs/communication_steps.png]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from magpipe_fmu import Pipe, default_fmu, start_values  # noqa: E402

STEPS = (0.5, 0.05, 0.005, 0.001)
MODES = (3, 6, 10)
SPAN = 20.0
SAMPLE = 0.5
SCENES = ("constant", "staircase", "ramps")


def run(fmu, scene, n, h_tau, tolerance):
    """eta1 at the sample points and the CPU time (s) of the stepping loop."""
    s = start_values(fmu)
    T0, Ba = s["T0"], 10.0 / s["P_per_Ba"]
    if scene == "constant":
        kw = dict(v=10.0, Ba=Ba, alpha=math.pi / 3, initial_state=0, initial_perturbation=1e-3)
        rate = 0.0
    else:
        kw = dict(v=3.0, Ba=Ba, alpha=0.0, initial_state=1)
        rate = (math.pi / 3) / SPAN
    pipe = Pipe(fmu, N=n, tolerance=tolerance, **kw)
    f, vr_alpha, vr_eta = pipe.fmu, pipe.vars["alpha"].valueReference, pipe.vars["eta1"].valueReference
    h = h_tau * T0
    steps = round(SPAN / h_tau)
    every = round(SAMPLE / h_tau)
    eta = []
    c = time.process_time()
    for k in range(steps):
        if scene == "staircase":
            f.setReal([vr_alpha], [rate * k * h_tau])
        elif scene == "ramps":
            f.setRealInputDerivatives([vr_alpha], [1], [rate / T0])
        f.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        y = f.getReal([vr_eta])[0]
        if (k + 1) % every == 0:
            eta.append(y)
    c = time.process_time() - c
    pipe.free()
    return eta, c


def overhead(fmu):
    """CPU per communication step of FMPy and the FMU boundary alone: the straight pipe at rest
    (v = 0, Ba = 0: the integrator has nothing to do), the same loop as `run`, 20,000 steps."""
    s = start_values(fmu)
    pipe = Pipe(fmu, v=0.0, Ba=0.0, alpha=0.0)
    f, vr_alpha, vr_eta = pipe.fmu, pipe.vars["alpha"].valueReference, pipe.vars["eta1"].valueReference
    h, steps = 0.001 * s["T0"], 20000
    best = math.inf
    for rep in range(3):
        c = time.process_time()
        for k in range(steps):
            f.setRealInputDerivatives([vr_alpha], [1], [0.0])
            f.doStep(currentCommunicationPoint=(k + steps * rep) * h, communicationStepSize=h)
            f.getReal([vr_eta])
        best = min(best, (time.process_time() - c) / steps)
    pipe.free()
    return best


def measure(fmu):
    tol = start_values(fmu)["tolerance"]
    rows = []
    per_call = overhead(fmu)
    print(f"FMPy loop and FMU boundary alone (pipe at rest): {per_call * 1e6:.1f} us per communication step")
    rows.append(dict(scene="overhead", N=0, h=0.001, cpu=per_call, ratio=1.0, error=0.0))
    print(f"Cost of 20 tau against the communication step h, through an FMPy loop (tolerance {tol}, solver auto)")
    print("| scene | N | h (tau) | steps | CPU (ms) | per step (us) | vs h = 0.5 | the same less FMPy's own cost | max error eta1 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for scene in SCENES:
        for n in MODES:
            ref, _ = run(fmu, "constant" if scene == "constant" else "ramps", n, SAMPLE, 1e-10)
            coarse = None
            for h in STEPS:
                eta, first = run(fmu, scene, n, h, tol)
                cpu = first if first > 2.0 else min([first] + [run(fmu, scene, n, h, tol)[1] for _ in range(2)])
                coarse = coarse or cpu
                err = max(abs(a - b) for a, b in zip(eta, ref))
                steps = round(SPAN / h)
                net = (cpu - steps * per_call) / (coarse - round(SPAN / STEPS[0]) * per_call)
                print(f"| {scene} | {n} | {h} | {steps} | {cpu * 1e3:.1f} | {cpu / steps * 1e6:.1f} | {cpu / coarse:.2f} | {net:.2f} | {err:.1e} |", flush=True)
                rows.append(dict(scene=scene, N=n, h=h, cpu=cpu, ratio=cpu / coarse, error=err))
    return rows


def chart(fmpy_rows, rust_rows, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    colours = {3: "tab:blue", 6: "tab:orange", 10: "tab:green"}
    for ax, scene in zip(axes, SCENES):
        for rows, style, label in ((rust_rows, "-o", "FMI functions (Rust)"), (fmpy_rows, "--s", "FMPy loop")):
            for n in MODES:
                pts = sorted((r["h"], r["cpu"]) for r in rows if r["scene"] == scene and r["N"] == n)
                if pts:
                    ax.loglog([p[0] for p in pts], [p[1] * 1e3 for p in pts], style, color=colours[n], label=f"N = {n}, {label}", ms=4)
        per_call = [r["cpu"] for r in fmpy_rows if r["scene"] == "overhead"]
        if per_call:
            hs = list(STEPS)
            ax.loglog(hs, [per_call[0] * SPAN / h * 1e3 for h in hs], ":", color="grey", label="FMPy loop alone")
        ax.set_title({"constant": "constant inputs (limit cycle onset)", "staircase": "slow alpha sweep, staircase", "ramps": "slow alpha sweep, input derivatives"}[scene])
        ax.set_xlabel("communication step h (tau)")
        ax.grid(True, which="both", alpha=0.3)
        ax.invert_xaxis()
    axes[0].set_ylabel("CPU for 20 tau (ms)")
    axes[2].legend(fontsize=7)
    fig.suptitle("20 tau at the FMU defaults (tolerance 1e-6): the cost against the communication step (flat = the step costs nothing)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fmu", default=default_fmu())
    ap.add_argument("--rust", help="the JSON of examples/communication_steps.rs")
    ap.add_argument("--out", default=str(HERE.parent / "docs" / "communication_steps.png"))
    args = ap.parse_args()
    rows = measure(args.fmu)
    rust = json.loads(pathlib.Path(args.rust).read_text()) if args.rust else []
    chart(rows, rust, pathlib.Path(args.out))


if __name__ == "__main__":
    main()
