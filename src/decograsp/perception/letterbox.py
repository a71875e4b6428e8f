"""Frames of any size and aspect into the segmenter's input, and back: aspect and scale kept.

The network was trained on square ``size`` x ``size`` images of the simulated camera, whose
frame spans :data:`TRAINED_FIELD_M` of table: it knows objects at that many input pixels per
metre. A frame is scaled by one factor for both axes (never squashed) and padded at the right
and bottom, up to at least the square, with the colour the input normalisation maps to zero
(the value torchvision pads its own batches with). The factor is:

- with the camera known (the loop's detector, ``perception eval --data --calibration``):
  :func:`matched_scale`, which gives objects the size in pixels they had in training, so a
  640 x 480 or 1280 x 720 RealSense frame shows them as the network learnt them. A frame
  wider than the trained field then makes a wider input (at most :data:`MAX_SIDE_FACTOR`
  times the square's side), which costs time in proportion;
- without: the longer side fills the square (a plain letterbox).

A square frame of the simulated camera gets the same factor either way and is resized
exactly as before letterboxing existed. The masks that come back cover the scaled frame
(the top-left :func:`fitted_shape` of the input), with one frame-pixels-per-mask-pixel
scale per axis. Training (:class:`~decograsp.perception.data.dataset.SegmentationDataset`)
letterboxes its images the same way: matched to their camera where it is given
(``perception train --calibration``), plainly otherwise.
"""

from __future__ import annotations

import torch
from torch import nn

from decograsp.cameras.model import PinholeCamera

# Normalisation per input channel: torchvision's ImageNet RGB figures, then depth's own
# (already scaled, so mean 0 and std 1).
CHANNEL_MEAN = (0.485, 0.456, 0.406, 0.0)
CHANNEL_STD = (0.229, 0.224, 0.225, 1.0)
PAD_RGB_UINT8 = tuple(round(255 * m) for m in CHANNEL_MEAN[:3])
# Table width across the training frames: the simulated camera's 2 * 1 m * tan(18 deg)
# (tests/perception/test_letterbox.py holds it to sim/scene.py).
TRAINED_FIELD_M = 0.6498
MAX_SIDE_FACTOR = 2.0  # a matched input's longer side is at most this many squares


def fitted_shape(height: int, width: int, size: int, scale: float | None = None) -> tuple[int, int]:
    """``(h, w)`` of a frame scaled by ``scale`` (None: so its longer side is ``size``)."""
    s = size / max(height, width) if scale is None else scale
    return max(1, round(height * s)), max(1, round(width * s))


def input_shape(height: int, width: int, size: int, scale: float | None = None) -> tuple[int, int]:
    """``(h, w)`` of the network's input for such a frame: fitted, then padded to the square."""
    h, w = fitted_shape(height, width, size, scale)
    return max(h, size), max(w, size)


def frame_scale(
    height: int, width: int, size: int, scale: float | None = None
) -> tuple[float, float]:
    """Frame pixels per letterboxed pixel along (u, v)."""
    h, w = fitted_shape(height, width, size, scale)
    return width / w, height / h


def matched_scale(camera: PinholeCamera, size: int) -> float:
    """Input pixels per frame pixel that give objects on the table their trained size.

    Capped so that the input's longer side stays within :data:`MAX_SIDE_FACTOR` squares.
    """
    k = camera.intrinsics
    s = size / TRAINED_FIELD_M * camera.metres_per_pixel()
    return min(s, MAX_SIDE_FACTOR * size / max(k.width, k.height))


def letterbox(x: torch.Tensor, size: int, scale: float | None = None) -> torch.Tensor:
    """The ``(C, H, W)`` float image (colour in [0, 1]) as the network's input.

    Scaled by ``scale`` (None: the longer side fills the square), padded to at least
    ``size`` x ``size``.
    """
    c, height, width = x.shape
    h, w = fitted_shape(height, width, size, scale)
    scaled = nn.functional.interpolate(
        x[None], size=(h, w), mode="bilinear", antialias=True, align_corners=False
    )[0]
    ch, cw = input_shape(height, width, size, scale)
    if (h, w) == (ch, cw):
        return scaled
    out = torch.tensor(CHANNEL_MEAN[:c], dtype=x.dtype)[:, None, None].repeat(1, ch, cw)
    out[:, :h, :w] = scaled
    return out
