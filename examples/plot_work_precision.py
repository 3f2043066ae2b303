#!/usr/bin/env python3
"""Charts of the work-precision benchmark (benches/work_precision.rs).

Reads target/bench/work_precision.csv, fidelity.csv and (if present) scipy.csv; writes
docs/work_precision.png (error vs CPU time, one panel per scene), docs/work_precision_rhs.png
(error vs right-hand-side calls) and docs/model_fidelity.png (model error and cost vs N,
quadrature nodes, exact vs cubic).

Run: .venv/bin/python examples/plot_work_precision.py
"""

import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

BENCH = "target/bench"
DOCS = "docs"
SCENES = {
    "a": "(a) static deflection, v = 5, N = 3",
    "b": "(b) limit cycle, v = 10, N = 3",
    "c": "(c) limit cycle, v = 10, N = 12 (stiff)",
    "d": "(d) v ramp 0 -> 10, N = 3 (scored up to v_cr)",
}
STYLE = {
    "rk4": ("tab:gray", "s"),
    "dopri5": ("tab:blue", "o"),
    "dop853": ("tab:green", "^"),
    "radau5": ("tab:red", "v"),
    "auto": ("black", "x"),
}


def read(path):
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        return list(csv.DictReader(fh))


def finite(x):
    try:
        v = float(x)
    except ValueError:
        return None
    return v if math.isfinite(v) and v > 0 else None


def work_precision(rows, scipy_rows, xkey, xlabel, out):
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    for ax, (scene, title) in zip(axes.flat, SCENES.items()):
        for method, (color, marker) in STYLE.items():
            pts = [(finite(r[xkey]), finite(r["error"]), r["setting"]) for r in rows if r["scene"] == scene and r["method"] == method]
            pts = [(x, e, s) for x, e, s in pts if x and e]
            if not pts:
                continue
            pts.sort(key=lambda p: -float(p[2]))  # ladder order: loosest tolerance / largest step first
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], marker=marker, color=color, label=method,
                      linestyle="--" if method == "auto" else "-")
        for r in rows:
            if r["scene"] == scene and r["method"] == "default":
                x, e = finite(r[xkey]), finite(r["error"])
                if x and e:
                    ax.loglog([x], [e], marker="*", markersize=16, color="gold", markeredgecolor="black", linestyle="none",
                              label="default", zorder=5)
        if scene == "b" and scipy_rows:
            key = "cpu_s" if xkey == "cpu_s" else "rhs_calls"
            for method in sorted({r["method"] for r in scipy_rows}):
                pts = [(finite(r[key]), finite(r["error"])) for r in scipy_rows if r["method"] == method]
                pts = sorted((x, e) for x, e in pts if x and e)
                if pts:
                    ax.loglog([p[0] for p in pts], [p[1] for p in pts], marker="D", linestyle=":", label=f"SciPy {method}")
        ax.axhline(1e-6, color="0.6", linewidth=0.8)
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("max |eta1 - ref| / range(eta1)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Work-precision: magpipe integrators through Simulation (error vs " + xlabel + ")")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote", out)


def fidelity(rows, out):
    if not rows:
        return
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for scene, marker in (("a", "o"), ("b", "s")):
        label = SCENES[scene].split(",")[0]
        m = [r for r in rows if r["scene"] == scene and r["axis"] == "modes"]
        ns = [int(r["modes"]) for r in m]
        axes[0].semilogy(ns, [max(float(r["error"]), 1e-17) for r in m], marker=marker, label=f"{label}: model error")
        ax2 = axes[0].twinx() if scene == "a" else ax2
        ax2.plot(ns, [float(r["cpu_default_s"]) * 1e3 for r in m], marker=marker, linestyle="--", color="tab:gray",
                 label=f"{label}: default CPU (ms)")
        q = [r for r in rows if r["scene"] == scene and r["axis"] == "nodes"]
        xs = [int(r["nodes_per_panel"]) * int(r["panels"]) for r in q]
        axes[1].semilogy(xs, [max(float(r["error"]), 1e-17) for r in q], marker=marker, label=f"{label}: model error")
        f = [r for r in rows if r["scene"] == scene and r["axis"] == "fidelity"]
        for r in f:
            axes[2].bar(f"{label}\ncubic", float(r["error"]), color="tab:orange")
    ax2.set_ylabel("CPU of the default method (ms)")
    axes[0].set_xlabel("Galerkin modes N")
    axes[0].set_ylabel("error vs N = 16 (a: trace, b: eta1 range)")
    axes[0].legend(fontsize=7, loc="upper right")
    ax2.legend(fontsize=7, loc="center right")
    axes[1].set_xlabel("quadrature nodes in total (N = 3)")
    axes[1].set_ylabel("error vs 2 x 40 nodes")
    axes[1].legend(fontsize=7)
    axes[2].set_yscale("log")
    axes[2].set_ylabel("cubic-Taylor vs exact (N = 3)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Model fidelity: error and cost vs N, quadrature nodes, exact vs cubic")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote", out)


def cost_at(points, target):
    """Cost at error `target`, interpolated log-log between the two runs that bracket it
    (points: (error, cost) of one method); None when no run reaches it."""
    pts = sorted((e, c) for e, c in points if e is not None and c is not None)
    for (e0, c0), (e1, c1) in zip(pts, pts[1:]):
        if e0 <= target <= e1:
            if e0 == e1:
                return min(c0, c1)
            w = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(c0) + w * (math.log(c1) - math.log(c0)))
    if pts and pts[0][0] <= target:
        # every run is more accurate than the target (stability-limited): the cheapest one
        return min(c for _, c in pts)
    return None


def summary_table(rows, scipy_rows):
    """Markdown table: CPU and RHS calls at error 1e-3 and 1e-6 per scene and method."""
    lines = ["| scene | method | CPU at 1e-3 (ms) | RHS at 1e-3 | CPU at 1e-6 (ms) | RHS at 1e-6 |", "|---|---|---|---|---|---|"]
    methods = list(STYLE) + ["scipy"]
    for scene in SCENES:
        for method in methods:
            if method == "scipy":
                if scene != "b" or not scipy_rows:
                    continue
                sel = scipy_rows
                label = "SciPy (best of its methods)"
            else:
                sel = [r for r in rows if r["scene"] == scene and r["method"] == method]
                label = method
            if not sel:
                continue
            cells = []
            for target in (1e-3, 1e-6):
                if method == "scipy":
                    best = None
                    for m in sorted({r["method"] for r in sel}):
                        mr = [r for r in sel if r["method"] == m]
                        c = cost_at([(finite(r["error"]), finite(r["cpu_s"])) for r in mr], target)
                        n = cost_at([(finite(r["error"]), finite(r["rhs_calls"])) for r in mr], target)
                        if c is not None and (best is None or c < best[0]):
                            best = (c, n, m)
                    cpu, rhs = (best[0], best[1]) if best else (None, None)
                    if best:
                        label = f"SciPy {best[2]} (best)"
                else:
                    cpu = cost_at([(finite(r["error"]), finite(r["cpu_s"])) for r in sel], target)
                    rhs = cost_at([(finite(r["error"]), finite(r["rhs_calls"])) for r in sel], target)
                cells += [f"{cpu * 1e3:.1f}" if cpu else "-", f"{rhs:.0f}" if rhs else "-"]
            lines.append(f"| {scene} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main():
    rows = read(os.path.join(BENCH, "work_precision.csv"))
    if not rows:
        print("no target/bench/work_precision.csv: run `cargo bench --bench work_precision` first", file=sys.stderr)
        sys.exit(1)
    scipy_rows = read(os.path.join(BENCH, "scipy.csv"))
    os.makedirs(DOCS, exist_ok=True)
    work_precision(rows, scipy_rows, "cpu_s", "CPU time (s)", os.path.join(DOCS, "work_precision.png"))
    work_precision(rows, scipy_rows, "rhs_calls", "right-hand-side calls", os.path.join(DOCS, "work_precision_rhs.png"))
    fidelity(read(os.path.join(BENCH, "fidelity.csv")), os.path.join(DOCS, "model_fidelity.png"))
    table = summary_table(rows, scipy_rows)
    with open(os.path.join(BENCH, "summary_table.md"), "w") as fh:
        fh.write(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
