"""Ba and alpha ramp inside a step when the master gives their derivatives
(fmi2SetRealInputDerivatives, order 1), as v does: one long step of a ramp equals the same ramp
in many short steps (the warm integrator takes the same path), ends where the ramp ends, and
differs from holding the input (the old behaviour, a staircase)."""

import math


def ramp(slave, T0, steps, rate_alpha, rate_ba, total=1.0):
    s = slave()
    s.init(v=3.0, Ba=0.02, alpha=0.3, initial_state=1)
    h = total * T0 / steps
    for _ in range(steps):
        s.fmu.setRealInputDerivatives([s.vr["alpha"], s.vr["Ba"]], [1, 1], [rate_alpha, rate_ba])
        s.step(h)
    assert not any(status >= 1 for status, _, _ in s.messages), s.text()
    return s.get("alpha", "Ba", "eta1", "zeta1")


def test_one_long_ramp_step_equals_many_short_ones_and_ends_on_the_ramp(slave, T0):
    ra, rb = 0.5 / T0, 0.01 / T0  # per second: alpha + 0.5 rad and Ba + 10 mT over T0
    long = ramp(slave, T0, 1, ra, rb)
    short = ramp(slave, T0, 50, ra, rb)
    assert math.isclose(long[0], 0.3 + 0.5, rel_tol=1e-12) and math.isclose(long[1], 0.03, rel_tol=1e-12)
    assert math.isclose(short[0], long[0], rel_tol=1e-12) and math.isclose(short[1], long[1], rel_tol=1e-12)
    # The tip follows the ramp the same way (tolerance 1e-6 relative, the default rtol).
    assert abs(short[2] - long[2]) <= 1e-5 * max(abs(long[2]), 1e-3), (short, long)
    # Holding the field over the step and jumping at its end is another motion.
    held = ramp(slave, T0, 1, 0.0, 0.0)
    assert abs(held[2] - long[2]) > 1e-3
