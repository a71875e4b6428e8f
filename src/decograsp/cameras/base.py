"""The camera interface: frames plus the geometry that turns pixels into table points."""

from __future__ import annotations

import abc

from decograsp.cameras.model import PinholeCamera
from decograsp.devices import Closing
from decograsp.types import Frame


class Camera(Closing, abc.ABC):
    """A colour camera above the table (simulated or a RealSense)."""

    @property
    @abc.abstractmethod
    def model(self) -> PinholeCamera:
        """Intrinsics and pose of the camera in the table frame."""

    @abc.abstractmethod
    def read(self) -> Frame:
        """Capture one frame (raises CameraTimeout or CameraError on failure)."""

    def close(self) -> None:
        """Release the device."""
