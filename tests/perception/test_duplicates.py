"""Duplicate detections: the filter that drops masks lying inside a higher-scoring one."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import torch

from builders import SHIPPED_PERCEPTION
from decograsp.cameras.sim import SimCamera
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.segmenter import overlapping
from decograsp.perception.segmenter_config import MAX_OVERLAP
from decograsp.sim import layouts
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import SimWorld
from decograsp.splits import job_seed

MODEL = SHIPPED_PERCEPTION


def _box(x0: int, y0: int, x1: int, y1: int) -> torch.Tensor:
    m = torch.zeros(40, 40, dtype=torch.bool)
    m[y0:y1, x0:x1] = True
    return m


def test_a_piece_of_a_higher_scoring_mask_is_dropped_and_neighbours_are_kept() -> None:
    whole = _box(0, 0, 20, 20)
    piece = _box(2, 2, 12, 12)  # wholly inside the whole
    neighbour = _box(16, 0, 36, 20)  # a fifth of it overlaps the whole
    masks = torch.stack([whole, piece, neighbour])
    assert overlapping(masks, 0.7).tolist() == [False, True, False]
    assert overlapping(masks, 1.0).tolist() == [False, False, False]  # off
    assert overlapping(masks, 0.15).tolist() == [False, True, True]


def test_only_kept_masks_suppress_and_the_higher_score_wins() -> None:
    a = _box(0, 0, 20, 20)
    b = _box(0, 0, 20, 20)  # a's duplicate: dropped
    c = _box(10, 0, 30, 20)  # half inside a and half inside b: kept (at 0.7)
    masks = torch.stack([a, b, c])
    assert overlapping(masks, 0.7).tolist() == [False, True, False]
    # In the other order the piece c comes first and suppresses nothing of a's size.
    assert overlapping(torch.stack([c, a]), 0.7).tolist() == [False, False]
    assert overlapping(torch.zeros(0, 40, 40, dtype=torch.bool), 0.7).tolist() == []


def _duplicated_scene() -> tuple:
    """A dev-split cluster where the shipped model reads one toy mouse twice, once as a
    remote control."""
    seg = load_segmenter(MODEL)
    world = SimWorld(SceneConfig(roster=seg.config.classes))
    layouts.apply(
        world, layouts.make_layout("cluster", world, np.random.default_rng(job_seed("dev", 0, 19)))
    )
    with SimCamera(world) as cam:
        frame = cam.read()
    return seg, frame


def test_duplicates_are_kept_as_deployed_and_dropped_by_the_filter() -> None:
    seg, frame = _duplicated_scene()
    ids = frame.instance_ids

    def on_one_object(instances: list) -> dict[int, list[str]]:
        seen: dict[int, list[str]] = {}
        for inst in instances:
            k, n = np.unique(ids[inst.mask & (ids >= 0)], return_counts=True)
            seen.setdefault(int(k[n.argmax()]), []).append(inst.class_name)
        return seen

    assert seg.max_overlap == MAX_OVERLAP == 1.0  # off as deployed (docs/perception.md)
    twice = {k: v for k, v in on_one_object(seg.predict(frame.rgb)).items() if len(v) > 1}
    assert any(len(set(v)) > 1 for v in twice.values()), "no cross-class duplicate here"
    seg.max_overlap = 0.7  # the remote control's mask lies about 0.9 inside the mouse's
    full = seg.predict(frame.rgb)
    once = on_one_object(full)
    assert all(len(once[k]) == 1 for k in twice)
    # The same instances at the working resolution.
    small = seg.predict(frame.rgb, full_masks=False)
    assert [i.class_name for i in small] == [i.class_name for i in full]
