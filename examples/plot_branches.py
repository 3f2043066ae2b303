"""The branch figures from the CSV files of examples/branch_diagrams.rs (run both with
`cargo xtask figures`):

    docs/branches_bifurcation.png  eta1 of the equilibria versus v, S = 1, alpha = pi, P = 8..15:
                                   stable (solid) and unstable (dotted) branches, folds, branch
                                   points and Hopf points, and the branch rule's path
    docs/branches_bistability.png  number of stable equilibria at v = 0 over (alpha, P), S = 1..4

    python examples/plot_branches.py [--data out/branches] [--out docs]
"""

import argparse
import csv
import math
import pathlib
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def bifurcation(data, out):
    curves = rows(data / "bifurcation.csv")
    points = rows(data / "bifurcation_points.csv")
    path = rows(data / "bifurcation_path.csv")
    ps = sorted({float(r["P"]) for r in curves})
    fig, axes = plt.subplots(1, len(ps), figsize=(4 * len(ps), 3.6), sharey=True)
    for ax, p in zip(axes, ps):
        groups = defaultdict(list)
        for r in curves:
            if float(r["P"]) == p:
                groups[(r["branch"], r["mirror"])].append((float(r["v"]), float(r["eta1"]), r["stable"] == "1"))
        for (name, _), pts in groups.items():
            color = "tab:blue" if name == "buckled" else "tab:gray"
            # Split into runs of equal stability.
            run = [pts[0]]
            for a in pts[1:]:
                if a[2] != run[-1][2]:
                    run.append(a)
                    draw(ax, run, color)
                    run = [a]
                else:
                    run.append(a)
            draw(ax, run, color)
        marks = {"fold": ("o", "tab:red"), "branch point": ("s", "tab:green"), "Hopf": ("^", "tab:purple")}
        for kind, (m, c) in marks.items():
            sel = [(float(r["v"]), float(r["eta1"])) for r in points if float(r["P"]) == p and r["kind"] == kind]
            if sel:
                ax.plot(*zip(*sel), m, color=c, ms=6, mfc="none", label=kind, zorder=3)
        rule = [(float(r["v"]), float(r["eta1"])) for r in path if float(r["P"]) == p]
        if rule:
            ax.plot(*zip(*rule), color="tab:orange", lw=6, alpha=0.3, zorder=1, label="branch rule's path")
            v_cr = float([r for r in path if float(r["P"]) == p][0]["v_cr"])
            kind = {"1": "flutter", "2": "fold, nothing stable"}.get([r for r in path if float(r["P"]) == p][0]["instability"], "")
            ax.axvline(v_cr, color="k", lw=0.8, ls="--")
            ax.text(v_cr, 0.93, f" v_cr = {v_cr:.3f}\n {kind}", fontsize=7, va="top", transform=ax.get_xaxis_transform())
        ax.set_title(f"S = 1, α = π, P = {p:g}")
        ax.set_xlabel("v")
        ax.set_xlim(0, 6)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("η1 of the equilibrium")
    axes[-1].legend(fontsize=7, loc="lower right")
    fig.text(0.5, 0.003, "solid: stable, dotted: unstable; the buckled branch and its mirror image (buckling_side = -1); "
             "N = 3, β = 0.142, γ = 18.9, μ = 5e-3 (examples/branch_diagrams.rs)", ha="center", va="bottom", fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(out / "branches_bifurcation.png", dpi=100)
    plt.close(fig)


def draw(ax, run, color):
    if len(run) < 2:
        return
    v, e, s = zip(*run)
    # A run holds the points of one stability plus the first point of the next (to join them).
    ax.plot(v, e, color=color, lw=1.6 if s[0] else 1.0, ls="-" if s[0] else ":", zorder=2)


def bistability(data, out):
    table = rows(data / "bistability.csv")
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8), sharey=True)
    cmap = matplotlib.colors.ListedColormap(["#dddddd", "#9ecae1", "#fdae6b", "#e6550d", "#a50f15"])
    for ax, s in zip(axes, range(1, 5)):
        sel = [r for r in table if int(r["S"]) == s]
        alphas = sorted({float(r["alpha"]) for r in sel})
        ps = sorted({float(r["P"]) for r in sel})
        grid = np.zeros((len(ps), len(alphas)))
        ia = {a: i for i, a in enumerate(alphas)}
        ip = {p: i for i, p in enumerate(ps)}
        for r in sel:
            grid[ip[float(r["P"])], ia[float(r["alpha"])]] = int(r["stable"])
        im = ax.pcolormesh(np.degrees(alphas), ps, grid, cmap=cmap, vmin=-0.5, vmax=4.5, shading="nearest")
        ax.set_title(f"S = {s}")
        ax.set_xlabel("α (deg)")
        ax.set_xticks([0, 90, 180, 270, 360])
    axes[0].set_ylabel("P")
    fig.colorbar(im, ax=axes, ticks=range(5), label="stable equilibria found by the branch search")
    fig.suptitle("Stable static equilibria at v = 0 over the field (α, P)")
    fig.text(0.45, -0.04, "deflated Newton from the straight pipe, the equilibria of the neighbouring P and seeds along modes 1-2; "
             "N = 3 (examples/branch_diagrams.rs)", ha="center", va="bottom", fontsize=7)
    fig.savefig(out / "branches_bistability.png", dpi=100, bbox_inches="tight")
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(ROOT / "out" / "branches"))
    ap.add_argument("--out", default=str(ROOT / "docs"))
    args = ap.parse_args()
    data, out = pathlib.Path(args.data), pathlib.Path(args.out)
    bifurcation(data, out)
    bistability(data, out)
    print(f"wrote {out / 'branches_bifurcation.png'} and {out / 'branches_bistability.png'}")


if __name__ == "__main__":
    main()
