"""Full top-view mask areas M of the catalog classes, as rendered by the 600 x 600 camera.

M is the mask of the whole object seen alone (the denominator of the paper's mask ratio
r = m / M). These are measured once, by rendering each class alone at the table centre with
the default 600 x 600 overhead camera, and stored in ``full_mask_areas.json`` beside this
file; regenerate after changing the catalog or the camera with
``scripts/measure_mask_areas.py``. They serve the rule of which instances count as visible
in the training data and the evaluation (a labelling rule: kept as measured, so datasets
stay byte-identical) and the catalog table. The loop's mask ratio uses M for the camera in
use, computed from the geometry (:mod:`decograsp.perception.mask_areas`, within 1 % of these).
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

from decograsp.errors import ConfigError

AREAS_FILE = Path(__file__).with_name("full_mask_areas.json")
REFERENCE_SIZE = (600, 600)


@cache
def _stored() -> dict[str, int]:
    return json.loads(AREAS_FILE.read_text())["pixels_at_600x600"]


def full_mask_area(class_name: str, width: int = 600, height: int = 600) -> float:
    """M of ``class_name`` in pixels for a ``width`` x ``height`` image of the working camera.

    Raises:
        ConfigError: for a class without a stored area (regenerate the file).

    """
    try:
        pixels = _stored()[class_name]
    except KeyError:
        raise ConfigError(
            f"no full mask area stored for {class_name!r}; run scripts/measure_mask_areas.py"
        ) from None
    return pixels * (width * height) / (REFERENCE_SIZE[0] * REFERENCE_SIZE[1])
