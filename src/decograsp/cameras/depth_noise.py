"""What an active-stereo depth camera (RealSense D4xx) does to an exact depth image.

MuJoCo's depth render is exact and has no holes; a RealSense's depth is neither. A model
that learns from depth must see the second kind, so the simulated depth is degraded the
way Intel documents its D400 cameras (the "Tuning depth cameras for best performance"
and "Depth camera D400 datasheet" notes):

- **Noise that grows with the square of the distance**: the stereo RMS error is
  ``z^2 * subpixel / (focal_px * baseline)``; for a D435 at 848 x 480 (focal about 424 px,
  baseline 50 mm, subpixel 0.08) that is about 3.8 mm at 1 m. It is spatially correlated
  (the matcher works on windows), modelled here as Gaussian noise drawn on a grid
  ``CORRELATION_PX`` coarser and upsampled.
- **Holes at depth edges**: the two imagers see past a near object's edge differently, so
  a band beside each jump in depth has no match (the occlusion shadow), a few pixels wide.
- **Scattered holes** where the matcher finds no texture or too little light (dark, shiny
  or very uniform surfaces), and the depth unit's **quantisation** (1 mm by default).

A hole is 0, as the SDK gives it. The model is a documented approximation, not a sensor
simulation: good enough that a network or a filter trained on it does not rely on exact
depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.geometry import dilate


@dataclass(frozen=True)
class StereoDepthNoise:
    """RealSense-like degradation of an exact depth image (metres; see the module docstring).

    Attributes:
        rms_at_1m: Depth RMS error at 1 m, metres; it scales with the squared distance.
        correlation_px: Pixels over which the noise is correlated.
        edge_step: A jump in depth larger than this between neighbours is an edge, metres.
        edge_band_px: Width of the band of holes beside each edge, pixels.
        hole_fraction: Fraction of the other pixels without depth.
        unit: Depth quantisation, metres (the device's depth unit).
    """

    rms_at_1m: float = 0.0038
    correlation_px: int = 4
    edge_step: float = 0.008
    edge_band_px: int = 2
    hole_fraction: float = 0.01
    unit: float = 0.001

    def apply(self, depth: NDArray[np.floating], rng: np.random.Generator) -> NDArray[np.float32]:
        """A degraded copy of ``depth`` (H, W) metres; 0 (or NaN) in ``depth`` stays a hole."""
        z = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0)
        h, w = z.shape
        c = max(1, self.correlation_px)
        coarse = rng.standard_normal((-(-h // c), -(-w // c)))
        noise = np.kron(coarse, np.ones((c, c)))[:h, :w]
        noisy = z + noise * self.rms_at_1m * z**2
        valid = z > 0
        jump = np.zeros_like(valid)  # both pixels of each jump, so the band is symmetric
        across, down = (np.abs(np.diff(z, axis=a)) > self.edge_step for a in (1, 0))
        jump[:, 1:] |= across
        jump[:, :-1] |= across
        jump[1:, :] |= down
        jump[:-1, :] |= down
        jump = dilate(jump, self.edge_band_px)  # the edges grown into bands
        holes = jump | (rng.random((h, w)) < self.hole_fraction) | ~valid
        if self.unit > 0:
            noisy = np.round(noisy / self.unit) * self.unit
        return np.where(holes, 0.0, noisy).astype(np.float32)


D435 = StereoDepthNoise()  # a D435 at 848 x 480 looking down from about 1 m
