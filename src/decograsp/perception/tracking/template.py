"""Following a detected object between detections: its last view as a template.

Mask R-CNN takes 100-150 ms a frame on 2 cores; a moving object must be followed in every
camera frame. :class:`MaskTemplate` keeps the detected object's image patch (its mask's
bounding box and a margin of what is around it) and finds it again in a later frame with
OpenCV's normalised cross-correlation (``cv2.matchTemplate``, ``TM_CCOEFF_NORMED``), in a
window around where the object is expected, to a fraction of a pixel (a parabola through
the peak and its neighbours). The shift of the patch, back-projected at the object's
mid-height as the detection's pose was, moves the detection's position; the angle is kept
(the template does not rotate, and a sliding object keeps its heading).

A match under ``min_score`` is no view of the object: the arm over it, or the object gone.
Where the arm is known to hide part of the window (``hidden``: its silhouette, from its
joints), the correlation is taken over the pixels still seen only (a masked normalised
cross-correlation, from six plain correlations), so that the part of the object beside
the gripper is still found; with less than ``MIN_SEEN`` of the patch seen, no match.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.errors import PerceptionError
from decograsp.objects.board import import_cv2
from decograsp.perception.calibration import mid_height
from decograsp.perception.depth import image_pixels
from decograsp.types import Detection, ObjectPose

MARGIN_PX = 6  # of the surroundings kept around the mask's box: its edges are the contrast
MIN_SCORE = 0.7  # correlation below which a match is no view of the object
MIN_SIDE_PX = 8  # a template smaller than this (a sliver of a mask) is not kept
MIN_SEEN = 0.4  # share of the patch that must be seen for a match beside the arm


@dataclass(frozen=True)
class TemplateMatch:
    """Where the template was found in one frame.

    Attributes:
        pose: The object's table-frame pose there (the detection's angle).
        score: The peak correlation, in [-1, 1].
        shift_px: The patch's shift from where it was taken, pixels (u, v).
    """

    pose: ObjectPose
    score: float
    shift_px: tuple[float, float]


def _gray(rgb: NDArray[np.uint8]) -> NDArray[np.float32]:
    return np.asarray(rgb, dtype=np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)


def _peak_offset(left: float, centre: float, right: float) -> float:
    """Sub-pixel offset of a peak from three samples (a parabola), within half a pixel."""
    curvature = left - 2 * centre + right
    if curvature >= 0:
        return 0.0
    return float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))


def masked_ccoeff(
    window: NDArray[np.float32], seen: NDArray[np.bool_], patch: NDArray[np.float32]
) -> NDArray[np.float32]:
    """``TM_CCOEFF_NORMED`` over the window's seen pixels only, at every shift.

    Shifts with less than ``MIN_SEEN`` of the patch seen score -1.
    """
    cv2 = import_cv2()

    def corr(a: NDArray[np.float32], b: NDArray[np.float32]) -> NDArray[np.float32]:
        return cv2.matchTemplate(a, b, cv2.TM_CCORR)

    m = seen.astype(np.float32)
    img, tpl = window / 255.0 * m, patch / 255.0  # in [0, 1]: float32 sums stay exact enough
    ones = np.ones_like(tpl)
    n = corr(m, ones)
    si, sii, sit = corr(img, ones), corr(img * img, ones), corr(img, tpl)
    st, stt = corr(m, tpl), corr(m, tpl * tpl)
    k = np.maximum(n, 1.0)
    cov = sit - si * st / k
    var = (sii - si * si / k) * (stt - st * st / k)
    scores = np.where(var > 1e-9, cov / np.sqrt(np.maximum(var, 1e-12)), -1.0)
    return np.where(n >= MIN_SEEN * tpl.size, scores, -1.0).astype(np.float32)


class MaskTemplate:
    """A detected object's patch, located again in later frames.

    Args:
        rgb: The frame the detection was made in.
        detection: The detection, with its mask.
        camera: The camera model the detection's pose was computed with.
        min_score: Correlation below which a match is rejected.

    Raises:
        PerceptionError: the detection has no mask, or too small a one.
    """

    def __init__(
        self,
        rgb: NDArray[np.uint8],
        detection: Detection,
        camera: PinholeCamera,
        min_score: float = MIN_SCORE,
    ) -> None:
        if detection.mask is None:
            raise PerceptionError("a template needs the detection's mask")
        h, w = rgb.shape[:2]
        vs, us = image_pixels(detection.mask, detection.mask_scale, (h, w))
        if len(vs) == 0:
            raise PerceptionError("a template needs a non-empty mask")
        top, left = max(0, int(vs.min()) - MARGIN_PX), max(0, int(us.min()) - MARGIN_PX)
        bottom, right = min(h, int(vs.max()) + MARGIN_PX + 1), min(w, int(us.max()) + MARGIN_PX + 1)
        if min(bottom - top, right - left) < MIN_SIDE_PX:
            raise PerceptionError(f"a {right - left}x{bottom - top} px patch is too small to track")
        self.patch = _gray(rgb[top:bottom, left:right])
        self.corner = (left, top)  # where the patch was taken, pixels (u, v)
        self.detection = detection
        self.camera = camera
        self.min_score = min_score
        self.z = mid_height(detection.class_name)
        ((self._u0, self._v0),) = camera.project([[detection.pose.x, detection.pose.y, self.z]])

    def locate(
        self,
        rgb: NDArray[np.uint8],
        expected: ObjectPose,
        radius: float,
        hidden: NDArray[np.bool_] | None = None,
    ) -> TemplateMatch | None:
        """The object in ``rgb``, searched within ``radius`` metres of ``expected``.

        ``hidden``: (H, W) True where the arm covers the scene (its silhouette); those
        pixels are left out of the correlation. Returns None when the window leaves the
        image or the best match is under ``min_score``.
        """
        cv2 = import_cv2()
        ((u, v),) = self.camera.project([[expected.x, expected.y, self.z]])
        reach = radius / self.camera.metres_per_pixel(self.z)
        ph, pw = self.patch.shape
        # The patch's corner if the object is where it is expected, and the window around.
        cu, cv = self.corner[0] + u - self._u0, self.corner[1] + v - self._v0
        h, w = rgb.shape[:2]
        left, top = max(0, int(cu - reach)), max(0, int(cv - reach))
        right, bottom = min(w, int(cu + reach) + pw + 1), min(h, int(cv + reach) + ph + 1)
        if right - left < pw + 2 or bottom - top < ph + 2:
            return None
        window = _gray(rgb[top:bottom, left:right])
        covered = None if hidden is None else hidden[top:bottom, left:right]
        if covered is not None and covered.any():
            scores = masked_ccoeff(window, ~covered, self.patch)
        else:
            scores = cv2.matchTemplate(window, self.patch, cv2.TM_CCOEFF_NORMED)
        row, col = np.unravel_index(int(np.argmax(scores)), scores.shape)
        score = float(scores[row, col])
        if not np.isfinite(score) or score < self.min_score:
            return None
        du = dv = 0.0
        if 0 < col < scores.shape[1] - 1:
            du = _peak_offset(*(float(s) for s in scores[row, col - 1 : col + 2]))
        if 0 < row < scores.shape[0] - 1:
            dv = _peak_offset(*(float(s) for s in scores[row - 1 : row + 2, col]))
        shift = (left + col + du - self.corner[0], top + row + dv - self.corner[1])
        new, old = self.camera.pixel_to_table(
            [[self._u0 + shift[0], self._v0 + shift[1]], [self._u0, self._v0]], z=self.z
        )
        p = self.detection.pose
        pose = ObjectPose(p.x + float(new[0] - old[0]), p.y + float(new[1] - old[1]), p.theta)
        return TemplateMatch(pose, score, shift)
