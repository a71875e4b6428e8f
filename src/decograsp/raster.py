"""Pixel-grid operations that cameras and perception share."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def dilate(mask: NDArray[np.bool_], pixels: int) -> NDArray[np.bool_]:
    """``mask`` grown by ``pixels`` steps of its 4-neighbours (a diamond), as a new array."""
    out = np.asarray(mask, dtype=bool).copy()
    for _ in range(pixels):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out
