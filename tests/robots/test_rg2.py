"""The RG2 adapter against the fake Compute Box (no network)."""

import pytest

from decograsp.errors import GripperError
from decograsp.robots.rg2 import RG2Gripper
from fakes.compute_box import FakeComputeBox


def gripper(box: FakeComputeBox, **kw) -> RG2Gripper:
    return RG2Gripper("192.168.1.1", client_factory=box, busy_timeout=0.5, **kw).connect()


def test_grip_on_an_object_reports_grip_detected_and_the_width() -> None:
    box = FakeComputeBox(object_width=0.052)
    with gripper(box) as g:
        assert g.grip(force=25.0) is True
        status = g.status()
        assert status.width == pytest.approx(0.052, abs=1e-4) and not status.busy
        assert box.writes[-1] == (0, [250, 0, 16])  # 25 N, 0 mm, grip with offset
        g.open()
        assert g.status().width == pytest.approx(0.110) and not g.status().grip_detected
    assert box.closed


def test_closing_on_nothing_is_no_grip() -> None:
    with gripper(FakeComputeBox()) as g:
        assert g.grip() is False
        assert g.status().width == pytest.approx(0.0)


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ({"io_error": True}, "failed"),
        ({"error_response": True}, "error"),
        ({"stuck_busy": True}, "still busy"),
        ({"safety_error": True}, "safety"),
    ],
)
def test_faults_end_in_one_gripper_error_without_retries(fault, message) -> None:
    box = FakeComputeBox(object_width=0.05)
    g = RG2Gripper("h", client_factory=box, busy_timeout=0.2).connect()
    for key, value in fault.items():
        setattr(box, key, value)
    with pytest.raises(GripperError, match=message):
        g.grip()
    assert len(box.writes) <= 1  # at most the one command: nothing retried or re-sent


def test_unreachable_box_and_bad_requests_are_refused_before_sending() -> None:
    with pytest.raises(GripperError, match="cannot reach"):
        RG2Gripper("10.0.0.9", client_factory=FakeComputeBox(reachable=False)).connect()
    box = FakeComputeBox()
    g = gripper(box)
    for width, force in ((0.2, 20.0), (-0.01, 20.0), (0.05, 80.0), (0.05, 1.0)):
        with pytest.raises(GripperError, match="not sent"):
            g.move(width, force)
    assert box.writes == []
    with pytest.raises(GripperError, match="not connected"):
        RG2Gripper("h", client_factory=box).status()


def test_missing_pymodbus_names_the_extra(monkeypatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "pymodbus.client", None)  # import now raises ImportError
    with pytest.raises(ImportError, match=r"decograsp\[real\]"):
        RG2Gripper("h").connect()
