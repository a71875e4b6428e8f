"""Stand-in segmenters for scoring tests: fixed, readable outputs instead of a network's.

Each reports the world classes, the deployed thresholds and an RGB config, as
``perception eval`` reads them from a real :class:`~decograsp.perception.segmenter.Segmenter`.
"""

from dataclasses import dataclass, field

import numpy as np

from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.types import Instance


@dataclass
class _Segmenter:
    classes: tuple[str, ...] = class_names(ObjectSet.world)
    score_threshold: float = 0.5
    max_overlap: float = 1.0
    last_infer_ms: float = 0.0
    config: object = field(init=False)

    def __post_init__(self) -> None:
        self.config = type("Config", (), {"classes": self.classes, "uses_depth": False})()


class PatchSegmenter(_Segmenter):
    """Reports one 'apple' on a fixed patch of every image: bare table on an empty layout."""

    def predict(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> list[Instance]:
        mask = np.zeros(rgb.shape[:2], dtype=bool)
        mask[40:80, 40:80] = True
        return [Instance("apple", 0.9, mask, (40.0, 40.0, 80.0, 80.0))]


class DarkSegmenter(_Segmenter):
    """Reports every dark region as an 'eggplant': on a bare white table, the arm."""

    def predict(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> list[Instance]:
        mask = rgb.mean(axis=2) < 90
        if mask.sum() < 50:
            return []
        rows, cols = np.nonzero(mask)
        box = (float(cols.min()), float(rows.min()), float(cols.max()), float(rows.max()))
        return [Instance("eggplant", 0.9, mask, box)]
