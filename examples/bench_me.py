"""Work-precision of Model Exchange (FMPy + SUNDIALS CVODE on the ME interface of MagPipe.fmu)
against the co-simulation FMU's own integrator (solver = 0, automatic: DOP853 below rtol 1e-6)
on the limit cycle at v = 10, P = 10, alpha = pi/3, S = 1, N = 3 over 100 tau from a small
perturbation of the static equilibrium. Error: max |eta1 - eta1_ref| on the output grid
(0.05 tau), reference DOP853 at tolerance 1e-12 through co-simulation. For each target error the
cheapest run of each interface that reaches it is compared: CPU-time ratio ME / CS. Both go
through FMPy's simulate_fmu with the same output grid. Run by `cargo xtask bench`.
"""

import argparse
import math
import pathlib
import time

import numpy as np
from fmpy import read_model_description, simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fmu", default=str(ROOT / "target" / "fmu" / "MagPipe.fmu"))
    ap.add_argument("--tau", type=float, default=100.0)
    ap.add_argument("--runs", type=int, default=2, help="best CPU time of this many runs")
    args = ap.parse_args()
    md = read_model_description(args.fmu)
    start = {v.name: v.start for v in md.modelVariables}
    T0, Ba = float(start["T0"]), 10.0 / float(start["P_per_Ba"])
    scene = {"v": 10.0, "Ba": Ba, "alpha": math.pi / 3, "S": 1, "initial_state": 1, "initial_perturbation": 1e-2}
    grid = dict(stop_time=args.tau * T0, output_interval=0.05 * T0, output=["eta1"])

    def run(fmi_type, tol, **extra):
        best, res = math.inf, None
        for _ in range(args.runs):
            c = time.process_time()
            if fmi_type == "ModelExchange":
                res = simulate_fmu(args.fmu, fmi_type=fmi_type, solver="CVode", relative_tolerance=tol, start_values=scene, **grid)
            else:
                res = simulate_fmu(args.fmu, fmi_type=fmi_type, start_values={**scene, "tolerance": tol, **extra}, **grid)
            best = min(best, time.process_time() - c)
        return res, best

    ref, _ = run("CoSimulation", 1e-12, solver=4)
    t_ref, e_ref = ref["time"], ref["eta1"]
    print(f"v = 10 onto the limit cycle, {args.tau:g} tau: eta1 in [{e_ref.min():.4f}, {e_ref.max():.4f}] over the run (reference DOP853 1e-12)")
    rows = {"ModelExchange": [], "CoSimulation": []}
    for fmi_type, tols in (("ModelExchange", [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11]), ("CoSimulation", [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9])):
        for tol in tols:
            res, cpu = run(fmi_type, tol, solver=0)
            n = min(len(res["time"]), len(t_ref))
            err = float(np.max(np.abs(res["eta1"][:n] - e_ref[:n])))
            rows[fmi_type].append((tol, err, cpu))
            label = "ME  FMPy CVODE (BDF, dense)" if fmi_type == "ModelExchange" else "CS  FMU auto (solver = 0)"
            print(f"{label:30s} rtol {tol:7.0e}: max |eta1 error| {err:9.2e}, CPU {cpu:7.3f} s")
    print("\nCPU-time ratio at equal accuracy (cheapest run reaching the error; > 1: ME is slower)")
    for target in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        me = [c for _, e, c in rows["ModelExchange"] if e <= target]
        cs = [c for _, e, c in rows["CoSimulation"] if e <= target]
        if me and cs:
            print(f"  error <= {target:7.0e}: ME {min(me):7.3f} s, CS {min(cs):7.3f} s, ratio ME/CS = {min(me) / min(cs):5.2f}")
        else:
            print(f"  error <= {target:7.0e}: not reached by {'ME' if not me else 'CS'} in this sweep")


if __name__ == "__main__":
    main()
