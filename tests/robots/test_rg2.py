"""The RG2 adapter against the fake Compute Box (no network)."""

import time

import pytest

from decograsp.errors import GripperError
from decograsp.robots import rg2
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


FAULTS = [
    pytest.param({"io_error": True}, "failed", id="modbus-io-error"),
    pytest.param({"error_response": True}, "error", id="error-response"),
    pytest.param({"stuck_busy": True}, "still busy", id="stuck-busy"),
    pytest.param({"safety_error": True}, "safety", id="safety-bit"),
]


@pytest.mark.parametrize(("fault", "message"), FAULTS)
def test_after_any_fault_every_command_raises_without_a_modbus_request(fault, message) -> None:
    box = FakeComputeBox(object_width=0.05)
    g = RG2Gripper("h", client_factory=box, busy_timeout=0.2).connect()
    for key, value in fault.items():
        setattr(box, key, value)
    with pytest.raises(GripperError, match=message):
        g.grip()
    assert box.write_count == 1  # the one command: nothing retried or re-sent
    for key in fault:  # even with the box healthy again: only recover() clears the latch
        setattr(box, key, False)
    requests = len(box.requests)
    for command in (g.open, g.grip, g.status, g.wait_idle, lambda: g.move(0.05, 20.0)):
        with pytest.raises(GripperError, match="faulted"):
            command()
    assert len(box.requests) == requests  # not one read or write reached the box
    assert g.fault is not None


def test_recover_keeps_the_fault_while_the_box_is_unhealthy_and_clears_it_once_healthy() -> None:
    box = FakeComputeBox(object_width=0.05, stuck_busy=True)
    g = RG2Gripper("h", client_factory=box, busy_timeout=0.2).connect()
    with pytest.raises(GripperError, match="still busy"):
        g.open()
    writes = box.write_count
    with pytest.raises(GripperError, match="still reports busy"):
        g.recover()  # one status read, still busy: latched
    box.stuck_busy, box.io_error = False, True
    with pytest.raises(GripperError, match="failed"):
        g.recover()  # the read itself fails: latched
    box.io_error, box.safety_error = False, True
    with pytest.raises(GripperError, match="safety"):
        g.recover()
    with pytest.raises(GripperError, match="faulted"):
        g.open()
    assert box.write_count == writes and box.read_count >= 3
    box.safety_error = False  # the operator cleared it on the Compute Box
    status = g.recover()
    assert not status.busy and g.fault is None
    g.open()
    assert box.write_count == writes + 1


def test_a_hanging_request_faults_the_gripper_at_its_deadline(monkeypatch) -> None:
    monkeypatch.setattr(rg2, "REQUEST_MARGIN", 0.2)  # shortened for the test
    box = FakeComputeBox(hang_seconds=0.6)
    g = RG2Gripper("h", client_factory=box, timeout=0.1)
    t0 = time.monotonic()
    with pytest.raises(GripperError, match=r"did not return within 0\.3 s"):
        g.connect()
    assert time.monotonic() - t0 < 0.55  # not the 0.6 s the request hangs
    with pytest.raises(GripperError, match="still running"):
        g.recover()  # the old request is still inside the client
    time.sleep(0.4)
    box.hang_seconds = 0.0
    assert g.recover().width == pytest.approx(0.110)


def test_a_safety_bit_at_connection_faults_the_gripper() -> None:
    box = FakeComputeBox(safety_error=True)
    with pytest.raises(GripperError, match="safety"):
        RG2Gripper("h", client_factory=box).connect()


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
