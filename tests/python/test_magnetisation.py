"""The general piecewise-constant magnetisation through FMPy (docs/fmu.md: magnetisation_segments,
segment_end[k], magnetisation[k], magnetisation_angle[k])."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

from conftest import ALPHA

ERROR = 3


def pattern(*segments):
    """Start values of a pattern of (end, strength, angle) segments."""
    values = {"magnetisation_segments": len(segments)}
    for k, (end, m, phi) in enumerate(segments, start=1):
        values.update({f"segment_end[{k}]": end, f"magnetisation[{k}]": m, f"magnetisation_angle[{k}]": phi})
    return values


def limit_cycle(fmu_path, T0, Ba10, **start_values):
    """eta1 over 40 tau of the paper's flutter scene (v = 10, P = 10, alpha = pi/3) from a small offset."""
    r = simulate_fmu(
        fmu_path,
        stop_time=40 * T0,
        output_interval=0.05 * T0,
        start_values={"v": 10.0, "Ba": Ba10, "alpha": ALPHA, "initial_perturbation": 1e-2, **start_values},
        output=["eta1"],
    )
    return r["eta1"]


def test_pattern_of_three_alternating_segments_is_s_3(fmu_path, T0, Ba10):
    s3 = limit_cycle(fmu_path, T0, Ba10, S=3)
    as_pattern = limit_cycle(fmu_path, T0, Ba10, **pattern((1 / 3, 1.0, 0.0), (2 / 3, -1.0, 0.0), (1.0, 1.0, 0.0)))
    # The same quadrature and node values: the same trace, bit for bit.
    assert np.array_equal(s3, as_pattern)
    # Not vacuous: the flutter grew, and S = 1 differs.
    assert np.abs(s3).max() > 0.1
    assert not np.array_equal(s3, limit_cycle(fmu_path, T0, Ba10))


def test_a_direction_across_the_tangent_is_a_turned_field(fmu_path, T0, Ba10):
    # A uniform direction phi with field angle alpha is direction 0 with alpha - phi (docs/model.md M3).
    phi = 0.6
    turned = limit_cycle(fmu_path, T0, Ba10, **pattern((0.4, 1.0, phi), (1.0, -0.5, phi)))
    shifted = simulate_fmu(
        fmu_path,
        stop_time=40 * T0,
        output_interval=0.05 * T0,
        start_values={"v": 10.0, "Ba": Ba10, "alpha": ALPHA - phi, "initial_perturbation": 1e-2, **pattern((0.4, 1.0, 0.0), (1.0, -0.5, 0.0))},
        output=["eta1"],
    )["eta1"]
    # Different rounding (cos phi, sin phi) through 40 tau of flutter: measured 1.2e-12.
    assert np.abs(turned).max() > 0.05
    assert np.max(np.abs(turned - shifted)) < 1e-8


BAD = [
    ({"magnetisation_segments": 2}, "segment_end[2] = 1 rejected: must be above the previous end 1: the ends must increase"),
    (pattern((0.5, 1.0, 0.0), (0.4, 1.0, 0.0), (1.0, 1.0, 0.0)), "segment_end[2] = 0.4 rejected: must be above the previous end 0.5"),
    (pattern((0.5, 1.0, 0.0), (0.9, 1.0, 0.0)), "segment_end[2] = 0.9 rejected: must be 1: the last segment ends at the free end"),
    ({"magnetisation_segments": 17}, "magnetisation_segments = 17 rejected: must be in [0, 16]"),
    ({"magnetisation[3]": 12.0}, "magnetisation[3] = 12 rejected: must be in [-10, 10]"),
    ({"magnetisation_angle[1]": float("nan")}, "magnetisation_angle[1] = NaN rejected: not a finite number"),
    ({"segment_end[1]": 0.0}, "segment_end[1] = 0 rejected: must be > 0"),
]


@pytest.mark.parametrize("values,words", BAD)
def test_bad_patterns_give_fmi2error_with_a_message(slave, values, words):
    s = slave()
    with pytest.raises(FMICallException) as e:
        s.init(**values)
    assert e.value.status == ERROR, e.value
    assert words in s.text(), s.text()
    # Usable after a reset.
    s.fmu.reset()
    s.init(v=2.0)
    s.step(0.05)
    assert all(math.isfinite(x) for x in s.get("eta1", "tip_x"))


def test_the_pattern_parameters_in_the_model_description(md):
    by_name = {v.name: v for v in md.modelVariables}
    count = by_name["magnetisation_segments"]
    assert (count.causality, count.type, count.start, count.min, count.max) == ("parameter", "Integer", "0", "0", "16")
    for name, start, lo, hi in [("segment_end", "1", "0", "1"), ("magnetisation", "1", "-10", "10"), ("magnetisation_angle", "0", "-1000", "1000")]:
        elements = [by_name[f"{name}[{k}]"] for k in range(1, 17)]
        assert f"{name}[0]" not in by_name and f"{name}[17]" not in by_name
        assert [v.valueReference for v in elements] == list(range(elements[0].valueReference, elements[0].valueReference + 16))
        assert all((v.causality, v.variability, v.type, v.start, v.min, v.max) == ("parameter", "fixed", "Real", start, lo, hi) for v in elements), name
    assert by_name["magnetisation_angle[1]"].unit == "rad"
