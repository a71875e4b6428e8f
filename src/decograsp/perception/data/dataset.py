"""Torch view of a dataset folder for Mask R-CNN training, with ``transforms.v2``.

Targets follow torchvision's Mask R-CNN contract: ``boxes`` float XYXY pixels, ``labels``
int64 (1..K), ``masks`` uint8 (N, H, W). Images are resized once to the working
resolution here (so the network's own transform has nothing left to do), then augmented:
flips (a tabletop seen from above has no preferred handedness) and colour jitter.
``SanitizeBoundingBoxes`` drops instances that augmentation left without area.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset
from torchvision import tv_tensors
from torchvision.transforms import v2

from decograsp.errors import ConfigError
from decograsp.inputs import read_rgb
from decograsp.perception.data.coco import CocoDataset, decode_mask


class SegmentationDataset(Dataset[tuple[torch.Tensor, dict[str, torch.Tensor]]]):
    """Images and instance targets of a :class:`CocoDataset`.

    Args:
        coco: The loaded dataset.
        size: Working resolution (square), pixels.
        augment: Apply random flips and colour jitter.
        classes: The model's class list; the dataset's classes are mapped onto it by name.
    """

    def __init__(
        self, coco: CocoDataset, size: int, augment: bool, classes: tuple[str, ...] | None = None
    ) -> None:
        self.coco = coco
        self.size = size
        classes = classes or coco.classes
        missing = set(coco.classes) - set(classes)
        if missing:
            raise ConfigError(f"dataset classes not in the model: {', '.join(sorted(missing))}")
        self.label_map = {k + 1: classes.index(c) + 1 for k, c in enumerate(coco.classes)}
        steps: list[Any] = [v2.Resize((size, size), antialias=True)]
        if augment:
            steps += [
                v2.RandomHorizontalFlip(),
                v2.RandomVerticalFlip(),
                v2.ColorJitter(brightness=0.25, contrast=0.25, saturation=0.25, hue=0.03),
            ]
        steps += [v2.ToDtype(torch.float32, scale=True), v2.SanitizeBoundingBoxes()]
        self.transform = v2.Compose(steps)

    def __len__(self) -> int:
        return len(self.coco.images)

    def __getitem__(self, index: int) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        record = self.coco.images[index]
        path = self.coco.image_path(record)
        try:
            rgb = read_rgb(path)  # a writable copy for torch; a truncated file fails here
        except ConfigError as e:  # checked before training: the file changed since
            raise ConfigError(
                f"{e} (image {record.get('id')} of the dataset {self.coco.root}, changed"
                " since training started?): fix it, then rerun with --resume"
            ) from None
        h, w = rgb.shape[:2]
        anns = self.coco.annotations.get(record["id"], [])
        masks = (
            np.stack([decode_mask(a["segmentation"]) for a in anns])
            if anns
            else np.zeros((0, h, w), dtype=bool)
        )
        boxes = [[x, y, x + bw, y + bh] for x, y, bw, bh in (a["bbox"] for a in anns)]
        target = {
            "boxes": tv_tensors.BoundingBoxes(
                torch.tensor(boxes, dtype=torch.float32).reshape(-1, 4),
                format="XYXY",
                canvas_size=(h, w),
            ),
            "labels": torch.tensor(
                [self.label_map[a["category_id"]] for a in anns], dtype=torch.int64
            ),
            "masks": tv_tensors.Mask(torch.from_numpy(masks.astype(np.uint8))),
        }
        image = tv_tensors.Image(torch.from_numpy(rgb).permute(2, 0, 1))
        image, target = self.transform(image, target)
        return image.as_subclass(torch.Tensor), {
            "boxes": target["boxes"].as_subclass(torch.Tensor),
            "labels": target["labels"],
            "masks": target["masks"].as_subclass(torch.Tensor),
        }


def collate(batch: list[Any]) -> tuple[list[torch.Tensor], list[dict[str, torch.Tensor]]]:
    """Keep images and targets as lists (Mask R-CNN takes variable-size inputs)."""
    images, targets = zip(*batch, strict=True)
    return list(images), list(targets)
