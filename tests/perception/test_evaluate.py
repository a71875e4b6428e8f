"""perception eval: the depth filter as the loop runs it, tables made by loop grasps, and the
gripper hovering over a cluster."""

import numpy as np

from decograsp.loop.grasped_tables import after_grasps
from decograsp.perception.training.evaluate import evaluate
from fakes.segmenters import PatchSegmenter


def test_depth_filter_removes_a_phantom_on_bare_table() -> None:
    seg = PatchSegmenter()
    colour = evaluate(seg, scenes=1, seed=0, layout="empty", progress=False)  # type: ignore[arg-type]
    assert colour["false_positives"] == 1 and colour["depth_filter"] is False
    depth = evaluate(seg, scenes=1, seed=0, layout="empty", progress=False, depth=True)  # type: ignore[arg-type]
    assert depth["false_positives"] == 0 and depth["n_predictions"] == 0
    assert depth["depth_filter"] is True


def test_a_table_after_loop_grasps_is_scored_with_toppled_angle_keys() -> None:
    seg = PatchSegmenter()
    report = evaluate(
        seg, scenes=1, seed=0, layout="grasped", progress=False, after_grasps=after_grasps
    )  # type: ignore[arg-type]
    assert report["layout"] == "grasped" and report["n_instances"] >= 3
    assert report["n_angle_instances_toppled"] == 0  # nothing matched the patch
    assert report["angle_err_deg_median_toppled"] is None


def test_the_command_line_offers_every_evaluation_layout() -> None:
    from decograsp.cli.options import EvalLayoutKind
    from decograsp.perception.training.evaluate import LAYOUTS

    assert [k.value for k in EvalLayoutKind] == [str(k) for k in LAYOUTS]


def test_a_hovered_table_has_the_gripper_over_one_of_its_objects(clean_world) -> None:
    import math

    from decograsp.perception.training.evaluate import _hover_over_an_object
    from decograsp.robots.base import HOVER_Z
    from decograsp.sim import layouts

    layouts.apply(
        clean_world, layouts.make_layout("cluster", clean_world, np.random.default_rng(2))
    )
    _hover_over_an_object(clean_world, np.random.default_rng(0))
    x, y, z = clean_world.tcp_position()
    gaps = [math.hypot(o.pose.x - x, o.pose.y - y) for o in clean_world.objects_on_table()]
    assert min(gaps) < 0.01 and abs(z - HOVER_Z) < 0.01
    report = evaluate(PatchSegmenter(), scenes=1, seed=0, layout="hovered", progress=False)  # type: ignore[arg-type]
    assert report["layout"] == "hovered" and report["n_instances"] >= 3
