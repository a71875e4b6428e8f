import math

import numpy as np
import pytest

from decograsp.geometry import rotvec_to_matrix
from decograsp.robots.units import (
    BaseFromTable,
    metres_to_rg2,
    newtons_to_rg2,
    rg2_to_metres,
    rg2_to_newtons,
)


def test_rg2_register_units_round_trip() -> None:
    assert metres_to_rg2(0.110) == 1100 and rg2_to_metres(1100) == pytest.approx(0.110)
    assert metres_to_rg2(0.00005) in (0, 1)  # half a register step rounds, never crashes
    for v in (0, 1, 457, 1100):
        assert metres_to_rg2(rg2_to_metres(v)) == v
    assert newtons_to_rg2(40.0) == 400 and rg2_to_newtons(400) == pytest.approx(40.0)
    for v in (0, 3, 250, 400):
        assert newtons_to_rg2(rg2_to_newtons(v)) == v


@pytest.mark.parametrize("frame_yaw", [0.0, math.pi / 2, -2.5])
def test_table_poses_round_trip_through_the_base_frame(frame_yaw) -> None:
    t = BaseFromTable.planar(0.42, -0.1, -0.02, frame_yaw)
    for x, y, z, yaw in [(0.0, 0.0, 0.18, 0.0), (0.2, -0.1, 0.05, 1.2), (-0.25, 0.2, 0.3, -1.5)]:
        pose = t.tcp_pose(x, y, z, yaw)
        assert len(pose) == 6
        bx, by, bz, byaw = t.table_pose(pose)
        assert (bx, by, bz) == pytest.approx((x, y, z), abs=1e-12)
        assert byaw == pytest.approx(yaw, abs=1e-9)
    # The tool points down in any case: its z axis is -z of the table (and base here).
    r = rotvec_to_matrix(t.tcp_pose(0.0, 0.0, 0.2, 0.7)[3:])
    np.testing.assert_allclose(r[:, 2], [0.0, 0.0, -1.0], atol=1e-12)
    # Degrees: a 90 deg yaw of the table frame turns table +x into base +y.
    quarter = BaseFromTable.planar(0.0, 0.0, 0.0, math.radians(90))
    assert quarter.tcp_pose(0.1, 0.0, 0.0, 0.0)[:2] == pytest.approx([0.0, 0.1], abs=1e-12)
