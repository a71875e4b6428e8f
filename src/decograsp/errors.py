"""The one error hierarchy of decograsp.

Every failure a user can cause or meet in normal operation is one of these; the CLI turns
them into one clear line and a non-zero exit code.
"""


class DecograspError(Exception):
    """Base class of every error raised on purpose by decograsp."""


class ConfigError(DecograspError, ValueError):
    """A configuration or argument is invalid (unknown class, bad colour, bad size...)."""


class LayoutError(DecograspError):
    """A scene layout cannot be realised (e.g. too many objects for the free area)."""


class SimulationError(DecograspError):
    """The physics diverged or MuJoCo reported a numerical warning."""


class RobotError(DecograspError):
    """The robot could not execute a command (fault, stop, disconnect, unreachable target)."""


class UnreachableError(RobotError):
    """The inverse kinematics found no joint configuration within tolerance and limits."""


class SafetyViolation(RobotError):
    """A command was rejected by the safety layer before it reached any driver."""


class GripperError(RobotError):
    """The gripper reported an error, did not answer, or stayed busy past its deadline."""


class MissingDependency(DecograspError, ImportError):
    """An optional package (an extra: ``real``, ``cluster``, ``viz``) is not installed."""


class CameraError(DecograspError):
    """A camera could not deliver a valid frame."""


class CameraTimeout(CameraError):
    """No frame arrived within the deadline."""


class StaleFrame(CameraError):
    """The camera delivered the same frame again (its frame counter did not advance)."""


class CheckpointError(DecograspError):
    """A model file is missing, truncated, tampered with or of the wrong architecture."""


class PerceptionError(DecograspError):
    """Perception could not produce a result for a frame."""


class CalibrationError(PerceptionError):
    """A table calibration that cannot be trusted, or a calibration file that is unusable.

    Untrusted: too few or collinear points, a singular or ill-conditioned fit, a large
    reprojection error. Unusable: missing, malformed, or made for another camera.
    """


class JobsFailed(DecograspError):
    """Some jobs of a parallel run failed (raised, crashed their worker, or timed out).

    The others finished and were kept; rerunning the same command retries the failed ones.
    """
