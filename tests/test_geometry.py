import math

import numpy as np

from decograsp.geometry import matrix_to_rotvec, rotvec_to_matrix, wrap_half_turn


def test_rotation_vectors_round_trip_including_half_turns() -> None:
    rng = np.random.default_rng(0)
    vectors = [rng.normal(size=3) for _ in range(50)]
    vectors += [np.array([math.pi, 0, 0]), np.array([0, 0, math.pi]), np.zeros(3)]
    vectors += [np.array([1.0, 1.0, 0.0]) / math.sqrt(2) * math.pi]
    for v in vectors:
        angle = np.linalg.norm(v)
        if angle > math.pi:  # the same rotation has a shorter vector
            v = v / angle * (angle - 2 * math.pi * math.ceil((angle - math.pi) / (2 * math.pi)))
        r = rotvec_to_matrix(v)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(rotvec_to_matrix(matrix_to_rotvec(r)), r, atol=1e-9)


def test_half_turn_wrapping_keeps_angles_in_the_jaws_range() -> None:
    for theta in (-7.0, -math.pi / 2, 0.3, math.pi / 2, 4.0):
        w = wrap_half_turn(theta)
        assert -math.pi / 2 <= w < math.pi / 2
        assert math.isclose(math.cos(2 * w), math.cos(2 * theta), abs_tol=1e-12)
