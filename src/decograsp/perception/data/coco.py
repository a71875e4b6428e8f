"""The dataset format of decograsp: COCO instance segmentation, one folder per dataset.

A dataset folder holds::

    annotations.json    COCO: images, annotations (RLE masks), categories
    images/             the image files named by ``images[].file_name``

Category ids are 1..K in the order of the dataset's fixed class list; 0 is the background
(as torchvision's Mask R-CNN expects). Masks are compressed RLE (pycocotools), ``bbox`` is
``[x, y, w, h]`` in pixels, ``area`` the mask's pixel count. ``annotations.json`` is
written last and atomically, so a folder with one is complete.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pycocotools import mask as mask_utils

from decograsp.errors import ConfigError
from decograsp.storage import atomic_write_json

ANNOTATIONS = "annotations.json"
IMAGES = "images"


def encode_mask(mask: NDArray[np.bool_]) -> dict[str, Any]:
    """Compressed RLE of a binary (H, W) mask, JSON-ready (``counts`` as str)."""
    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    rle["counts"] = rle["counts"].decode("ascii")
    return rle


def decode_mask(rle: dict[str, Any]) -> NDArray[np.bool_]:
    """Binary (H, W) mask of a compressed or uncompressed RLE."""
    if isinstance(rle.get("counts"), list):
        rle = mask_utils.frPyObjects(rle, *rle["size"])
    elif isinstance(rle.get("counts"), str):
        rle = {"size": rle["size"], "counts": rle["counts"].encode("ascii")}
    return mask_utils.decode(rle).astype(bool)


def bbox_of(mask: NDArray[np.bool_]) -> list[float]:
    """COCO ``[x, y, w, h]`` of a mask's pixels (pixel edges, so a single pixel is 1x1)."""
    vs, us = np.nonzero(mask)
    if len(us) == 0:
        return [0.0, 0.0, 0.0, 0.0]
    x0, y0 = float(us.min()), float(vs.min())
    return [x0, y0, float(us.max()) + 1.0 - x0, float(vs.max()) + 1.0 - y0]


def annotation(
    ann_id: int, image_id: int, category_id: int, mask: NDArray[np.bool_], **extra: Any
) -> dict[str, Any]:
    """One COCO annotation for ``mask``; ``extra`` keys (e.g. ``visible_ratio``) are kept."""
    return {
        "id": ann_id,
        "image_id": image_id,
        "category_id": category_id,
        "segmentation": encode_mask(mask),
        "area": int(mask.sum()),
        "bbox": bbox_of(mask),
        "iscrowd": 0,
        **extra,
    }


@dataclass
class CocoDataset:
    """A loaded dataset: the COCO dict plus where its images live.

    Attributes:
        root: The dataset folder.
        classes: Class names; class ``classes[k]`` has category id ``k + 1``.
        images: COCO image records.
        annotations: COCO annotation records grouped by image id.
        info: The COCO ``info`` block (generator settings, seed...).
    """

    root: Path
    classes: tuple[str, ...]
    images: list[dict[str, Any]]
    annotations: dict[int, list[dict[str, Any]]] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def image_path(self, image: dict[str, Any]) -> Path:
        """Absolute path of an image record's file."""
        return self.root / image["file_name"]


def categories(classes: Sequence[str]) -> list[dict[str, Any]]:
    """COCO categories for a class list (ids from 1; 0 is the background)."""
    return [
        {"id": k + 1, "name": name, "supercategory": "object"} for k, name in enumerate(classes)
    ]


def write_dataset(
    root: str | Path,
    classes: Sequence[str],
    images: list[dict[str, Any]],
    annotations: list[dict[str, Any]],
    info: dict[str, Any] | None = None,
) -> Path:
    """Write ``annotations.json`` atomically (after the images are in place)."""
    payload = {
        "info": info or {},
        "images": images,
        "annotations": annotations,
        "categories": categories(classes),
    }
    return atomic_write_json(Path(root) / ANNOTATIONS, payload)


def load_dataset(root: str | Path) -> CocoDataset:
    """Load a dataset folder.

    Raises:
        ConfigError: if the folder has no complete ``annotations.json`` or it is malformed.
    """
    root = Path(root)
    path = root / ANNOTATIONS
    if not path.is_file():
        raise ConfigError(f"{root} is not a dataset: {ANNOTATIONS} is missing (unfinished?)")
    try:
        data = json.loads(path.read_text())
        cats = sorted(data["categories"], key=lambda c: c["id"])
        if [c["id"] for c in cats] != list(range(1, len(cats) + 1)):
            raise ValueError("category ids must be 1..K")
        grouped: dict[int, list[dict[str, Any]]] = {im["id"]: [] for im in data["images"]}
        for ann in data["annotations"]:
            grouped[ann["image_id"]].append(ann)
    except (ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"{path} is not a valid COCO file: {e}") from None
    return CocoDataset(
        root, tuple(c["name"] for c in cats), data["images"], grouped, data.get("info", {})
    )
