"""The top-view ground truth perception is scored against, upright and toppled."""

import math

import numpy as np
import pytest

from decograsp.objects.catalog import get_class
from decograsp.sim import layouts
from decograsp.sim.truth import top_view
from decograsp.sim.world import Placement, SimWorld


def _about(axis: str, deg: float, yaw: float = 0.0) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z): a turn of ``deg`` about body ``axis``, then ``yaw`` about z."""
    h = math.radians(deg) / 2
    turn = np.array([math.cos(h), *(math.sin(h) * (np.array(list("xyz")) == axis))])
    z = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    w1, x1, y1, z1 = z
    w2, x2, y2, z2 = turn
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


def test_upright_objects_are_their_origin_and_yaw(clean_world: SimWorld) -> None:
    """In the resting pose the truth is what it always was: the origin and local x's yaw."""
    layouts.apply(
        clean_world, layouts.make_layout("scattered", clean_world, np.random.default_rng(3))
    )
    states = clean_world.objects_on_table()
    assert len(states) >= 5
    for state in states:
        view = top_view(clean_world, state.name)
        assert view.tilt_deg < 3.0 and not view.toppled
        assert math.hypot(view.pose.x - state.pose.x, view.pose.y - state.pose.y) < 2e-3
        if not get_class(state.class_name).symmetric:
            turn = abs(math.remainder(view.pose.theta - state.pose.theta, math.pi))
            assert math.degrees(turn) < 1.0, state.name


def test_rolled_object_keeps_its_axis_and_moves_its_centre(clean_world: SimWorld) -> None:
    """A screwdriver rolled onto its side: the centre is half its height beside the origin."""
    clean_world.place([Placement("screwdriver", 0.05, 0.02, 0.0, 0.05, _about("x", 90))])
    view = top_view(clean_world, "screwdriver")
    half = get_class("screwdriver").bounds()[2] / 2
    assert view.toppled and view.tilt_deg == pytest.approx(90.0, abs=1e-6)
    assert (view.pose.x, view.pose.y) == pytest.approx((0.05, 0.02 - half), abs=1e-6)
    assert view.pose.theta == pytest.approx(0.0, abs=1e-6)


def test_object_on_its_end_turns_its_axis(clean_world: SimWorld) -> None:
    """A juice box stood on its end: local x points up, so its long top-view axis is local y."""
    yaw = 0.3
    clean_world.place([Placement("juice_box", 0.0, 0.0, 0.0, 0.06, _about("y", 90, yaw))])
    view = top_view(clean_world, "juice_box")
    assert view.toppled
    turn = math.remainder(view.pose.theta - (yaw + math.pi / 2), math.pi)
    assert abs(turn) < 1e-6
    # the origin (the old base) is now at one side; the centre is half the height from it
    half = get_class("juice_box").bounds()[2] / 2
    assert (view.pose.x, view.pose.y) == pytest.approx(
        (half * math.cos(yaw), half * math.sin(yaw)), abs=1e-6
    )
