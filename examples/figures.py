"""The paper's figures 5-17 (Chen, Wang & Peng) reproduced through MagPipe.fmu, as PNGs
in docs/figures/ (run by `cargo xtask figures`, which builds the FMU and the venv first).

    fig05  v_cr versus P (critical_velocity output while Ba is stepped), S = 1..4
    fig06  static shapes (initial_state = 1, shape outputs), P = 10, S = 1, alpha = 0..pi
    fig07  static shapes, S = 1, alpha = pi/3, P = 5, 10, 15, 20
    fig08  static shapes, P = 10, alpha = pi/3, S = 1..4
    fig09  exact against cubic model (the FMU's model = 0, 1): tip amplitude versus v, P = 0, mu = 0
    fig10-12  bifurcation diagrams of theta1, zeta1, eta1 versus v, P = 10, alpha = pi/3, S = 1..4
    fig13  time traces at v = 10;  fig14/15 phase trajectories of zeta1 / eta1
    fig16  oscillating shapes at v = 10, S = 1..4;  fig17 at v = 6..9, S = 2
    numbers.json  the figures' headline numbers beside the paper's

Sweeps run on Dask (a LocalCluster with --workers processes by default, --scheduler ADDRESS
for a running cluster, --serial for none), with a progress bar each. The v grids are coarse
(step --dv, 0.25 by default) to keep the whole run to a few minutes on 2 cores; the captions
say so.

    python examples/figures.py [--fmu PATH] [--out docs/figures] [--serial | --scheduler ADDR] [--only fig05,fig10]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import sweeps  # noqa: E402
from magpipe_fmu import ROOT, default_fmu  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PI = math.pi
ALPHAS = [(0.0, "0"), (PI / 3, "π/3"), (2 * PI / 3, "2π/3"), (PI, "π")]
P10, A3 = 10.0, PI / 3
PAPER = "β = 0.142, γ = 18.9, μ = 5e-3, N = 3"


def panel_letter(i):
    return "abcd"[i]


def save(fig, out, name, caption):
    fig.text(0.5, 0.003, caption, ha="center", va="bottom", fontsize=7, wrap=True)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(out / f"{name}.png", dpi=100)
    plt.close(fig)


# ----- figure 5 ---------------------------------------------------------------------------

def fig05(sw, out, args, numbers):
    P = [float(p) for p in np.arange(0.0, 15.0 + 1e-9, args.dP)]
    tasks = [dict(S=S, alpha=a, P=P) for S in (1, 2, 3, 4) for a, _ in ALPHAS]
    res = sw.map(sweeps.vcr_task, tasks, desc="fig05 v_cr(P)")
    fig, axes = plt.subplots(2, 2, figsize=(9, 7.5), sharex=True)
    for i, S in enumerate((1, 2, 3, 4)):
        ax = axes.flat[i]
        for (a, label), r in zip(ALPHAS, [r for r in res if r["S"] == S]):
            ax.plot(r["P"], r["v_cr"], "o-", ms=3, label=f"α = {label}")
        ax.axhline(6.37, color="0.6", lw=0.6, ls=":")
        ax.set_title(f"({panel_letter(i)}) S = {S}", fontsize=10)
        ax.set_xlabel("P")
        ax.set_ylabel("v_cr")
        ax.legend(fontsize=7)
    save(fig, out, "fig05_vcr_vs_P", f"Fig. 5: critical flow velocity versus P (FMU output critical_velocity while Ba is stepped, ΔP = {args.dP:g}); "
         f"{PAPER}; dotted: the paper's field-free 6.37 (v_cr = 30 means stable up to the scan's end)")
    numbers["fig05"] = {"v_cr_P0": res[0]["v_cr"][0], "paper_v_cr_P0": 6.37,
                        "S1_P10": {label: r["v_cr"][P.index(10.0)] if 10.0 in P else None for (a, label), r in zip(ALPHAS, res[:4])},
                        "S1_P_max": {"P": P[-1], **{label: r["v_cr"][-1] for (a, label), r in zip(ALPHAS, res[:4])}}}
    return res


# ----- figures 6-8 ------------------------------------------------------------------------

def shapes_figure(sw, out, name, caption, panels, vs, desc):
    """panels: list of (title, S, P, alpha). Shapes for every v of vs plus v = v_cr."""
    vcr = sw.map(sweeps.vcr_task, [dict(S=S, alpha=a, P=[P]) for _, S, P, a in panels], desc=desc + " v_cr")
    tasks = []
    for (title, S, P, a), r in zip(panels, vcr):
        vc = r["v_cr"][0]
        for v in list(vs) + ([vc] if vc < max(vs) else []):
            tasks.append(dict(S=S, v=float(v), P=P, alpha=a))
    res = sw.map(sweeps.static_shape_task, tasks, desc=desc)
    fig, axes = plt.subplots(1, len(panels), figsize=(2.9 * len(panels), 3.3), sharey=True)
    for i, ((title, S, P, a), r) in enumerate(zip(panels, vcr)):
        ax = axes[i]
        vc = r["v_cr"][0]
        for s in res:
            if (s["S"], s["P"], s["alpha"]) != (S, P, a):
                continue
            if abs(s["v"] - vc) < 1e-12:
                style = dict(color="red", lw=1.6, zorder=3)
            elif s["v"] < vc:
                style = dict(color="C0", lw=0.9)
            else:
                style = dict(color="k", lw=0.8, ls="-.")
            ax.plot(s["y"], s["x"], **style)
        ax.set_title(f"({panel_letter(i)}) {title}\nv_cr = {vc:.2f}" if vc < 30 else f"({panel_letter(i)}) {title}\nstable to v = 30", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(-1.05, 1.05)
        ax.set_xlabel("y / L")
        if i == 0:
            ax.set_ylabel("x / L (gravity down)")
    axes[0].invert_yaxis()
    save(fig, out, name, caption + f"; v = {', '.join(f'{v:g}' for v in vs)}: blue v < v_cr, red v = v_cr, black dash-dot v > v_cr (unstable, "
         f"unreal); FMU with initial_state = 1, shape outputs at xi = k/20; {PAPER}")
    return res


def fig06(sw, out, args, numbers):
    panels = [(f"α = {label}", 1, P10, a) for a, label in ALPHAS]
    shapes_figure(sw, out, "fig06_static_shapes_alpha", "Fig. 6: static shapes for P = 10, S = 1", panels, range(0, 11), "fig06 shapes")


def fig07(sw, out, args, numbers):
    panels = [(f"P = {P:g}", 1, P, A3) for P in (5.0, 10.0, 15.0, 20.0)]
    shapes_figure(sw, out, "fig07_static_shapes_P", "Fig. 7: static shapes for S = 1, α = π/3", panels, range(0, 11), "fig07 shapes")


def fig08(sw, out, args, numbers):
    panels = [(f"S = {S}", S, P10, A3) for S in (1, 2, 3, 4)]
    shapes_figure(sw, out, "fig08_static_shapes_S", "Fig. 8: static shapes for P = 10, α = π/3 (the paper's text gives no caption for Fig. 8; "
                  "these are its P and α)", panels, range(0, 11), "fig08 shapes")


# ----- figure 9 ---------------------------------------------------------------------------

def fig09(sw, out, args, numbers):
    """Exact against cubic (the FMU's model = 0 and 1): tip amplitude versus v at P = 0, mu = 0."""
    vs = [float(v) for v in np.arange(5.0, args.vmax + 1e-9, args.dv)]
    tasks = [dict(S=1, v=v, P=0.0, alpha=0.0, mu=0.0, model=m, t_transient=args.transient, t_record=args.record) for m in (0, 1) for v in vs]
    res = sw.map(sweeps.bifurcation_task, tasks, desc="fig09 exact vs cubic")
    fig, ax = plt.subplots(figsize=(6.5, 5.4))
    amp = {}
    for m, label, style in ((0, "geometrically exact (model = 0)", "k-o"), (1, "cubic Taylor truncation (model = 1)", "C3--s")):
        rs = [r for t, r in zip(tasks, res) if t["model"] == m]
        a = [0.5 * (r["range"]["eta1"][1] - r["range"]["eta1"][0]) for r in rs]
        amp[m] = a
        ax.plot([r["v"] for r in rs], a, style, ms=3, lw=1, label=label)
    vc = res[0]["critical_velocity"]
    ax.axvline(vc, color="0.5", lw=0.6, ls="--")
    ax.set_xlabel("v")
    ax.set_ylabel("tip transverse amplitude (half peak-to-peak of η1)")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 9: exact and cubic models, P = 0, μ = 0 (v_cr = {vc:.2f})", fontsize=10)
    save(fig, out, "fig09_exact_vs_cubic", f"Fig. 9: amplitude over {args.record:g} τ after {args.transient:g} τ (from q1 = 0.3), β = 0.142, γ = 18.9, "
         f"μ = 0, N = 3, Δv = {args.dv:g}. The paper compares with Païdoussis & Semler's cubic model in the transverse displacement; "
         "the FMU's cubic rung is cubic in θ, so the ordering of the curves need not be the paper's")
    numbers["fig09"] = {"v_cr_mu0": vc, "paper_v_cr_mu0": 6.17,
                        "amplitude_v10": {"exact": amp[0][vs.index(10.0)] if 10.0 in vs else None, "cubic": amp[1][vs.index(10.0)] if 10.0 in vs else None}}


# ----- figures 10-12 ----------------------------------------------------------------------

def bifurcation(sw, out, args, numbers):
    vs = [float(v) for v in np.arange(0.0, args.vmax + 1e-9, args.dv)]
    tasks = [dict(S=S, v=v, P=P10, alpha=A3, t_transient=args.transient, t_record=args.record) for S in (1, 2, 3, 4) for v in vs]
    res = sw.map(sweeps.bifurcation_task, tasks, desc="fig10-12 bifurcation")
    names = [("theta1", "θ1", "fig10_bifurcation_theta1", 10), ("zeta1", "ζ1", "fig11_bifurcation_zeta1", 11), ("eta1", "η1", "fig12_bifurcation_eta1", 12)]
    for key, sym, fname, num in names:
        fig, axes = plt.subplots(2, 2, figsize=(9, 7.5), sharex=True)
        for i, S in enumerate((1, 2, 3, 4)):
            ax = axes.flat[i]
            rs = [r for r in res if r["S"] == S]
            ax.plot([r["v"] for r in rs], [r["static"][key] for r in rs], "r:", lw=1.2, label="statics")
            for r in rs:
                ext = r["extrema"][key]
                ax.plot([r["v"]] * len(ext), ext, "k.", ms=2.5)
            vc = rs[0]["critical_velocity"]
            ax.axvline(vc, color="0.5", lw=0.6, ls="--")
            ax.set_title(f"({panel_letter(i)}) S = {S} (v_cr = {vc:.2f})", fontsize=10)
            ax.set_xlabel("v")
            ax.set_ylabel(sym)
        save(fig, out, fname, f"Fig. {num}: bifurcation diagram of {sym} (local extrema over {args.record:g} τ after {args.transient:g} τ, "
             f"from the static state with q1 + 0.3; stable points are the static state), P = 10, α = π/3, {PAPER}; "
             f"coarse grid Δv = {args.dv:g}; red dotted: statics; dashed: v_cr")
    for S in (1, 2):
        r = next(r for r in res if r["S"] == S and abs(r["v"] - 10.0) < 1e-9) if 10.0 in vs else None
        if r is not None:
            numbers[f"eta1_range_v10_S{S}"] = [round(x, 4) for x in r["range"]["eta1"]]
    numbers["paper_eta1_range_v10_S1"] = [-0.54, 0.56]
    numbers["paper_eta1_range_v10_S2"] = [-0.20, 0.72]
    numbers["v_cr_P10_alpha_pi3"] = {f"S{S}": next(r for r in res if r["S"] == S)["critical_velocity"] for S in (1, 2, 3, 4)}
    return res


# ----- figures 13-17 ----------------------------------------------------------------------

def traces(sw, out, args, numbers):
    kw = dict(P=P10, alpha=A3, t_transient=args.transient, t_record=args.trace, shape_every=1)
    tasks = [dict(S=S, v=10.0, **kw) for S in (1, 2, 3, 4)] + [dict(S=2, v=v, **kw) for v in (6.0, 7.0, 8.0, 9.0)]
    res = sw.map(sweeps.trace_task, tasks, desc="fig13-17 traces")
    v10 = res[:4]
    # Fig. 13: time traces.
    fig, axes = plt.subplots(2, 2, figsize=(9, 7.5))
    for i, r in enumerate(v10):
        ax = axes.flat[i]
        tau = np.array(r["tau"])
        last = tau >= tau[-1] - 3.0
        ax.plot(tau[last], np.array(r["eta1"])[last], label="η1")
        ax.plot(tau[last], np.array(r["zeta1"])[last], label="ζ1")
        ax.set_title(f"({panel_letter(i)}) S = {r['S']}", fontsize=10)
        ax.set_xlabel("τ (after the transient)")
        ax.legend(fontsize=7)
    save(fig, out, "fig13_time_traces", f"Fig. 13: tip displacements at v = 10, P = 10, α = π/3, {PAPER}: the last 3 τ of {args.trace:g} τ "
         f"recorded after {args.transient:g} τ")
    # Figs. 14, 15: phase trajectories (derivatives by central differences of the 0.01 s samples).
    for key, sym, num, fname in (("zeta1", "ζ1", 14, "fig14_phase_zeta1"), ("eta1", "η1", 15, "fig15_phase_eta1")):
        fig, axes = plt.subplots(2, 2, figsize=(9, 7.5))
        for i, r in enumerate(v10):
            ax = axes.flat[i]
            y = np.array(r[key])
            dy = np.gradient(y, np.array(r["tau"]))
            ax.plot(y[1:-1], dy[1:-1], lw=0.8)  # (the end points have one-sided differences only)
            ax.set_title(f"({panel_letter(i)}) S = {r['S']}", fontsize=10)
            ax.set_xlabel(sym)
            ax.set_ylabel(f"d{sym}/dτ")
        save(fig, out, fname, f"Fig. {num}: phase trajectories of {sym} at v = 10, P = 10, α = π/3, {PAPER} "
             f"(over {args.trace:g} τ after {args.transient:g} τ; d/dτ by central differences of the FMU's samples)")
    # Figs. 16, 17: oscillating shapes beside the static shape.
    for rs, num, fname, label in ((v10, 16, "fig16_oscillating_shapes_v10", lambda r: f"S = {r['S']}"),
                                  (res[4:], 17, "fig17_oscillating_shapes_S2", lambda r: f"v = {r['v']:g}")):
        fig, axes = plt.subplots(1, 4, figsize=(11.6, 3.3), sharey=True)
        for i, r in enumerate(rs):
            ax = axes[i]
            shapes = np.array(r["shapes"])
            npts = shapes.shape[1] // 2
            # Two periods or more (the flutter period is 0.25-0.3 τ): the last 0.6 τ of snapshots.
            tau_snap = np.array(r["shape_tau"])
            keep = tau_snap >= tau_snap[-1] - 0.6
            for s in shapes[keep]:
                ax.plot(s[npts:], s[:npts], color="C0", lw=0.4, alpha=0.6)
            sx, sy = r["static_shape"]
            ax.plot(sy, sx, "r", lw=1.8)
            ax.set_title(f"({panel_letter(i)}) {label(r)}", fontsize=10)
            ax.set_aspect("equal")
            ax.set_xlim(-1.05, 1.05)
            ax.set_xlabel("y / L")
        axes[0].set_ylabel("x / L (gravity down)")
        axes[0].invert_yaxis()
        what = "S = 1..4 at v = 10" if num == 16 else "S = 2 at v = 6, 7, 8, 9"
        save(fig, out, fname, f"Fig. {num}: oscillating shapes (blue, every 0.01 s over the last 0.6 τ of {args.trace:g} τ recorded) and the static shape (red), {what}, "
             f"P = 10, α = π/3, {PAPER}")
    for r in v10[:2]:
        numbers[f"trace_eta1_range_v10_S{r['S']}"] = [round(min(r["eta1"]), 4), round(max(r["eta1"]), 4)]
    return res


FIGURES = {"fig05": fig05, "fig06": fig06, "fig07": fig07, "fig08": fig08, "fig09": fig09, "fig10": bifurcation, "fig13": traces}
ALIASES = {"fig11": "fig10", "fig12": "fig10", "fig14": "fig13", "fig15": "fig13", "fig16": "fig13", "fig17": "fig13"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=default_fmu())
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    ap.add_argument("--serial", action="store_true", help="no Dask: run every task in this process")
    ap.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--only", default=None, help="comma-separated figures, e.g. fig05,fig10 (default: all)")
    ap.add_argument("--dv", type=float, default=0.25, help="v step of the bifurcation diagrams")
    ap.add_argument("--vmax", type=float, default=12.0)
    ap.add_argument("--dP", type=float, default=1.0, help="P step of Fig. 5")
    ap.add_argument("--transient", type=float, default=100.0, help="transient before recording, in tau")
    ap.add_argument("--record", type=float, default=30.0, help="recording window of the bifurcation points, in tau")
    ap.add_argument("--trace", type=float, default=20.0, help="recording window of Figs. 13-17, in tau")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    wanted = list(FIGURES) if not args.only else []
    for f in (args.only.split(",") if args.only else []):
        f = ALIASES.get(f.strip(), f.strip())
        if f not in FIGURES:
            raise SystemExit(f"unknown figure {f!r}; choose from {', '.join(sorted(set(FIGURES) | set(ALIASES)))}")
        if f not in wanted:
            wanted.append(f)
    numbers_file = out / "numbers.json"
    numbers = json.loads(numbers_file.read_text()) if numbers_file.is_file() else {}
    t0 = time.perf_counter()
    mode = "serial" if args.serial else "dask"
    with sweeps.Sweep(mode, scheduler=args.scheduler, workers=args.workers, fmu=args.fmu) as sw:
        for f in wanted:
            t1 = time.perf_counter()
            FIGURES[f](sw, out, args, numbers)
            numbers.setdefault("timing_s", {})[f] = round(time.perf_counter() - t1, 1)
            print(f"{f}: {time.perf_counter() - t1:.1f} s", flush=True)
    numbers.pop("timing_bifurcation_s", None)
    if not args.only:
        numbers["timing_total_s"] = round(time.perf_counter() - t0, 1)
        numbers["mode"] = "serial" if args.serial else (f"dask scheduler {args.scheduler}" if args.scheduler else f"dask LocalCluster, {args.workers} workers")
    numbers_file.write_text(json.dumps(numbers, indent=1, ensure_ascii=False) + "\n")
    print(json.dumps(numbers, indent=1, ensure_ascii=False))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
