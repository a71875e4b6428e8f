"""Regression tests of the shipped segmenter (models/perception)."""

from pathlib import Path

from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.checkpoint import WEIGHTS, load_segmenter
from decograsp.perception.training.evaluate import evaluate

MODEL = Path(__file__).resolve().parents[2] / "models" / "perception"


def test_shipped_model_loads_with_the_world_classes_and_stays_small() -> None:
    seg = load_segmenter(MODEL, classes=class_names(ObjectSet.world))
    assert seg.config.name == "lite"
    assert (MODEL / WEIGHTS).stat().st_size < 25e6
    assert (MODEL / "MODEL_CARD.md").read_text().count("|") > 20


def test_shipped_model_keeps_mask_ap50_on_a_fixed_held_out_set() -> None:
    report = evaluate(load_segmenter(MODEL), scenes=4, seed=500, background="brown", progress=False)
    assert report["mask_ap50"] >= 0.9
    assert report["class_accuracy"] >= 0.95
    assert report["center_err_mm_median"] <= 3.0
