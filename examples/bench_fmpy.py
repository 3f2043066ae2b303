"""Time the 100 tau limit cycle (v = 10, P = 10, alpha = pi/3, N = 3, default settings) through
FMPy's simulate_fmu at an output (= communication) interval of 0.01 tau: 10,000 fmi2DoStep calls.
Compare with tests/fmu_timing.rs (the same run through the C API from Rust, and the model alone)
to split the time into model, FMU boundary and FMPy. Run by `cargo xtask bench`.
"""

import argparse
import math
import pathlib
import time

from fmpy import read_model_description, simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fmu", default=str(ROOT / "target" / "fmu" / "MagPipe.fmu"))
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    md = read_model_description(args.fmu)
    start = {v.name: v.start for v in md.modelVariables}
    T0, Ba = float(start["T0"]), 10.0 / float(start["P_per_Ba"])
    scene = {"v": 10.0, "Ba": Ba, "alpha": math.pi / 3, "initial_state": 1, "initial_perturbation": 1e-3}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    rest = {"v": 0.0, "Ba": 0.0}
    cases = (
        ("limit cycle, all 49 outputs", scene, outputs),
        ("limit cycle, eta1 only", scene, ["eta1"]),
        # The straight pipe at rest: the integrator does next to nothing, so this is the cost of
        # FMPy plus the FMU boundary (and the output kinematics) for the same 10,000 steps.
        ("pipe at rest, all 49 outputs", rest, outputs),
        ("pipe at rest, eta1 only", rest, ["eta1"]),
    )
    for label, values, out in cases:
        best_wall, best_cpu = math.inf, math.inf
        for _ in range(args.runs):
            w, c = time.perf_counter(), time.process_time()
            r = simulate_fmu(args.fmu, stop_time=100 * T0, output_interval=0.01 * T0, start_values=values, output=out)
            best_wall, best_cpu = min(best_wall, time.perf_counter() - w), min(best_cpu, time.process_time() - c)
        print(f"FMPy simulate_fmu, 100 tau at 0.01 tau ({len(r) - 1} steps), {label}: {best_wall * 1e3:.0f} ms wall, {best_cpu * 1e3:.0f} ms CPU (best of {args.runs})")


if __name__ == "__main__":
    main()
