"""Following the chosen target from frame to frame.

:mod:`~decograsp.perception.tracking.base` (the :class:`Tracker` protocol, the kinds and
the factory), :mod:`~decograsp.perception.tracking.views` (the stages both trackers share),
:mod:`~decograsp.perception.tracking.gated` (the paper's loop's tracker),
:mod:`~decograsp.perception.tracking.fused` (the camera-rate loop's), and their parts: the
Kalman filter (:mod:`~decograsp.perception.tracking.kalman`) and the template matcher
(:mod:`~decograsp.perception.tracking.template`).
"""
