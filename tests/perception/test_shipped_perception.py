"""Regression tests of the shipped segmenter (models/perception)."""

import pytest

from builders import SHIPPED_PERCEPTION
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.checkpoint import WEIGHTS, load_segmenter
from decograsp.perception.training.evaluate import evaluate

MODEL = SHIPPED_PERCEPTION


def test_shipped_model_loads_with_the_world_classes_and_stays_small() -> None:
    seg = load_segmenter(MODEL, classes=class_names(ObjectSet.world))
    assert seg.config.name == "lite"
    assert (MODEL / WEIGHTS).stat().st_size < 25e6
    assert (MODEL / "MODEL_CARD.md").read_text().count("|") > 20


@pytest.mark.slow
def test_shipped_model_keeps_mask_ap50_on_a_fixed_held_out_set() -> None:
    report = evaluate(load_segmenter(MODEL), scenes=4, seed=500, background="brown", progress=False)
    assert report["mask_ap50"] >= 0.9
    assert report["class_accuracy"] >= 0.95
    assert report["center_err_mm_median"] <= 3.0


@pytest.mark.slow
def test_shipped_model_keeps_its_figures_on_four_aftermath_piles() -> None:
    """Toppled, leaning and stacked objects (dev seeds 1500000-1500003, white table)."""
    report = evaluate(load_segmenter(MODEL), scenes=4, seed=500, layout="aftermath", progress=False)
    assert report["n_instances"] >= 20 and report["n_angle_instances_toppled"] >= 5
    assert report["mask_ap50"] >= 0.72
    assert report["class_accuracy"] >= 0.82
    assert report["center_err_mm_median"] <= 5.0


@pytest.mark.slow
def test_an_empty_table_reports_false_positives_not_an_ap_with_the_arm_in_each_look() -> None:
    frames: list = []
    report = evaluate(
        load_segmenter(MODEL),
        scenes=3,
        seed=0,
        layout="empty",
        progress=False,
        on_scene=lambda i, rgb, preds: frames.append(rgb),
    )
    assert report["n_images"] == 3 and report["n_instances"] == 0
    assert report["mask_ap"] is None and report["mask_ap50"] is None
    assert report["per_class_ap50"] == {}
    assert report["false_positives"] == report["n_predictions"]
    # home, hover and clear view: three different arm poses over the same bare table
    assert all((a != b).any() for a, b in [(frames[0], frames[1]), (frames[1], frames[2])])
