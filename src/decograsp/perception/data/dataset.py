"""Torch view of a dataset folder for Mask R-CNN training, with ``transforms.v2``.

Targets follow torchvision's Mask R-CNN contract: ``boxes`` float XYXY pixels, ``labels``
int64 (1..K), ``masks`` uint8 (N, H, W). Images are letterboxed once into the working
resolution here (:mod:`~decograsp.perception.letterbox`: aspect kept, padded as at
inference, so the network's own transform has nothing left to do): plainly, or at the scale
the loop will give their camera's frames (``scale``, from the calibration), so that
fine-tuning shows objects at the size inference will. Then they are augmented: flips
(a tabletop seen from above has no preferred handedness) and colour jitter.
``SanitizeBoundingBoxes`` drops instances that augmentation left without area.

For an RGB-D segmenter (``depth``) each image's depth file is read, degraded as a RealSense
would show it (:class:`~decograsp.cameras.depth_noise.StereoDepthNoise`, a fresh draw each
time the image is used) and appended as a fourth channel
(:func:`~decograsp.perception.segmenter.depth_channel`) before the geometric
augmentation, so flips and resizing move colour and depth together; colour jitter touches
the colour channels only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset
from torchvision import tv_tensors
from torchvision.transforms import v2

from decograsp.cameras.depth_noise import D435, StereoDepthNoise
from decograsp.errors import ConfigError
from decograsp.inputs import open_image, read_rgb
from decograsp.perception.data.coco import CocoDataset, decode_depth, decode_mask
from decograsp.perception.letterbox import (
    CHANNEL_MEAN,
    PAD_RGB_UINT8,
    fitted_shape,
    input_shape,
)
from decograsp.perception.segmenter import depth_channel


class SegmentationDataset(Dataset[tuple[torch.Tensor, dict[str, torch.Tensor]]]):
    """Images and instance targets of a :class:`CocoDataset`.

    Args:
        coco: The loaded dataset.
        size: Working resolution (square), pixels.
        augment: Apply random flips and colour jitter.
        classes: The model's class list; the dataset's classes are mapped onto it by name.
        depth: Give RGB-D images (four channels); the dataset must have depth files.
        depth_noise: The sensor model applied to each depth image (None: exact depth).
        scale: Input pixels per image pixel, the camera's
            (:func:`~decograsp.perception.letterbox.matched_scale`); None: each image's
            longer side fills the square.

    Raises:
        ConfigError: dataset classes the model lacks; ``depth`` on a dataset without depth.
    """

    def __init__(
        self,
        coco: CocoDataset,
        size: int,
        augment: bool,
        classes: tuple[str, ...] | None = None,
        depth: bool = False,
        depth_noise: StereoDepthNoise | None = D435,
        scale: float | None = None,
    ) -> None:
        self.coco = coco
        self.size = size
        self.scale = scale
        self.depth = depth
        self.depth_noise = depth_noise
        if depth and not coco.has_depth:
            raise ConfigError(
                f"dataset {coco.root} has no depth images, which an RGB-D segmenter needs:"
                " make one with `decograsp data generate --depth`"
            )
        classes = classes or coco.classes
        missing = set(coco.classes) - set(classes)
        if missing:
            raise ConfigError(f"dataset classes not in the model: {', '.join(sorted(missing))}")
        self.label_map = {k + 1: classes.index(c) + 1 for k, c in enumerate(coco.classes)}
        flips: list[Any] = [v2.RandomHorizontalFlip(), v2.RandomVerticalFlip()] if augment else []
        self.jitter = (
            v2.ColorJitter(brightness=0.25, contrast=0.25, saturation=0.25, hue=0.03)
            if augment
            else None
        )
        # After the letterbox: RGB images are flipped and jittered as uint8, RGB-D ones
        # flipped here and jittered on their colour channels (:meth:`_rgbd`).
        jitter = [self.jitter] if self.jitter else []
        to_float = v2.ToDtype(torch.float32, scale=True)
        self.augment_rgb = v2.Compose([*flips, *jitter, to_float, v2.SanitizeBoundingBoxes()])
        self.augment_rgbd = v2.Compose([*flips, v2.SanitizeBoundingBoxes()])

    def _letterbox(self, h: int, w: int, fill: tuple[float, ...]) -> v2.Transform:
        """An ``h`` x ``w`` image into the input: aspect kept, padded with ``fill``."""
        fh, fw = fitted_shape(h, w, self.size, self.scale)
        ch, cw = input_shape(h, w, self.size, self.scale)
        steps: list[Any] = [v2.Resize((fh, fw), antialias=True)]
        if (fh, fw) != (ch, cw):
            pad = [0, 0, cw - fw, ch - fh]  # left, top, right, bottom
            steps.append(v2.Pad(pad, fill={tv_tensors.Image: fill, "others": 0}))
        return v2.Compose(steps)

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
        if self.depth:
            image, target = self._rgbd(image, record, target)
        else:
            image, target = self._letterbox(h, w, PAD_RGB_UINT8)(image, target)
            image, target = self.augment_rgb(image, target)
        return image.as_subclass(torch.Tensor), {
            "boxes": target["boxes"].as_subclass(torch.Tensor),
            "labels": target["labels"],
            "masks": target["masks"].as_subclass(torch.Tensor),
        }

    def _rgbd(
        self, image: torch.Tensor, record: dict[str, Any], target: dict[str, Any]
    ) -> tuple[torch.Tensor, dict[str, Any]]:
        """The four-channel image (colour in [0, 1], then depth) and its target, augmented."""
        path = self.coco.root / record["depth_file"]
        depth = decode_depth(np.array(open_image(path, what=f"depth {record['depth_file']!r}")))
        if depth.shape != tuple(image.shape[1:]):
            raise ConfigError(f"depth image {path} is {depth.shape}, its colour image is not")
        if self.depth_noise is not None:  # seeded by torch, like the other augmentations
            seed = int(torch.randint(0, 2**31 - 1, ()).item())
            depth = self.depth_noise.apply(depth, np.random.default_rng(seed))
        x = torch.cat([image.float().div_(255.0), torch.from_numpy(depth_channel(depth))[None]])
        h, w = depth.shape
        out, target = self._letterbox(h, w, CHANNEL_MEAN)(tv_tensors.Image(x), target)
        out, target = self.augment_rgbd(out, target)
        if self.jitter is not None:
            out[:3] = self.jitter(out[:3].as_subclass(torch.Tensor))
        return out, target


def collate(batch: list[Any]) -> tuple[list[torch.Tensor], list[dict[str, torch.Tensor]]]:
    """Keep images and targets as lists (Mask R-CNN takes variable-size inputs)."""
    images, targets = zip(*batch, strict=True)
    return list(images), list(targets)
