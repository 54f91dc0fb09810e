"""dist/ang follow REP-103 and the label rule of docs/architecture.md (observations table)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from simgen.observe import dist_ang, label, three_rule_model, wrap_degrees


def test_object_on_the_left_has_positive_angle() -> None:
    d, a = dist_ang(0.0, 0.0, 0.0, 0.0, 1.0)  # robot facing +x, object at +y (its left)
    assert np.isclose(d, 1.0) and np.isclose(a, 90.0)
    _, a = dist_ang(0.0, 0.0, np.pi / 2, 1.0, 0.0)  # facing +y, object at +x (its right)
    assert np.isclose(a, -90.0)
    _, a = dist_ang(0.0, 0.0, 0.0, -1.0, 0.0)  # behind: +180, never -180
    assert a == 180.0


finite = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=60)
@given(finite, finite, st.floats(-20, 20), finite, finite)
def test_angle_range_and_rigid_motion_invariance(
    x: float, y: float, yaw: float, ox: float, oy: float
) -> None:
    d, a = dist_ang(x, y, yaw, ox, oy)
    assert -180 < a <= 180
    # shifting and rotating the whole scene changes neither dist nor ang
    c, s = np.cos(0.7), np.sin(0.7)
    d2, a2 = dist_ang(
        c * x - s * y + 3, s * x + c * y - 1, yaw + 0.7, c * ox - s * oy + 3, s * ox + c * oy - 1
    )
    assert np.isclose(d, d2, atol=1e-9)
    if d > 1e-6:
        assert np.isclose(wrap_degrees(a - a2), 0.0, atol=1e-6) or np.isclose(
            abs(wrap_degrees(a - a2)), 360, atol=1e-6
        )


def test_label_and_three_rule_model() -> None:
    assert list(label(np.array([1.0, 1.0, 1.0]), np.array([0.9, 1.0, 1.1]))) == ["-", "+", "+"]
    assert list(three_rule_model(np.array([-120, -90, 0, 90, 90.5]))) == ["+", "-", "-", "-", "+"]
