"""Measure every catalog class's full top-view mask area M and store it for the library.

Run after changing the catalog or the camera::

    .venv/bin/python scripts/measure_mask_areas.py

It renders each class alone
(:func:`decograsp.perception.data.reference_areas.measure_full_mask_areas`) and rewrites
``src/decograsp/objects/full_mask_areas.json``; the test
``test_stored_full_mask_areas_match_a_fresh_render`` fails while the file is stale.
"""

from __future__ import annotations

from decograsp.objects.reference_areas import AREAS_FILE
from decograsp.perception.data.reference_areas import measure_full_mask_areas
from decograsp.storage import atomic_write_json


def main() -> None:
    """Measure every catalog class and write the areas file."""
    areas = measure_full_mask_areas()
    atomic_write_json(AREAS_FILE, {"pixels_at_600x600": areas, "camera": "overhead, 1.0 m"})
    print(f"wrote {AREAS_FILE} ({len(areas)} classes)")


if __name__ == "__main__":
    main()
