"""Frames of any size and aspect into the segmenter's square input, and back.

The network works on a square ``size`` x ``size`` image. A frame is scaled so that its
longer side fills it, the aspect ratio kept (one scale for both axes), and the rest padded
at the right and bottom with the colour the input normalisation maps to zero (the value
torchvision pads its own batches with). The masks that come back cover the scaled frame,
the top-left ``fitted_shape`` of the square, with one frame-pixels-per-mask-pixel scale per
axis: nothing is ever squashed, so a 640 x 480 or 1280 x 720 RealSense frame shows objects
with the proportions the network was trained on. A square frame is plainly resized, exactly
as before letterboxing existed.

Training (:class:`~decograsp.perception.data.dataset.SegmentationDataset`) letterboxes its
images the same way, so images of a camera of any aspect can be fine-tuned on.
"""

from __future__ import annotations

import torch
from torch import nn

# Normalisation per input channel: torchvision's ImageNet RGB figures, then depth's own
# (already scaled, so mean 0 and std 1).
CHANNEL_MEAN = (0.485, 0.456, 0.406, 0.0)
CHANNEL_STD = (0.229, 0.224, 0.225, 1.0)
PAD_RGB_UINT8 = tuple(round(255 * m) for m in CHANNEL_MEAN[:3])


def fitted_shape(height: int, width: int, size: int) -> tuple[int, int]:
    """``(h, w)`` of a ``height`` x ``width`` frame scaled so its longer side is ``size``."""
    s = size / max(height, width)
    return max(1, round(height * s)), max(1, round(width * s))


def frame_scale(height: int, width: int, size: int) -> tuple[float, float]:
    """Frame pixels per letterboxed pixel along (u, v)."""
    h, w = fitted_shape(height, width, size)
    return width / w, height / h


def letterbox(x: torch.Tensor, size: int) -> torch.Tensor:
    """The ``(C, H, W)`` float image (colour in [0, 1]) in the network's square input."""
    c, height, width = x.shape
    h, w = fitted_shape(height, width, size)
    scaled = nn.functional.interpolate(
        x[None], size=(h, w), mode="bilinear", antialias=True, align_corners=False
    )[0]
    if (h, w) == (size, size):
        return scaled
    out = torch.tensor(CHANNEL_MEAN[:c], dtype=x.dtype)[:, None, None].repeat(1, size, size)
    out[:, :h, :w] = scaled
    return out
