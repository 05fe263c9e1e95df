import numpy as np
import pytest

from dyngrasp.exceptions import MessageError
from dyngrasp.service import messages as msg
from dyngrasp.service.messages import (Grasps, JointCommand, MessageType, RgbdFrame, RobotState,
                                       decode, encode)


def frame():
    rng = np.random.default_rng(0)
    return RgbdFrame(rng.integers(0, 255, (24, 32, 3), dtype=np.uint8),
                     rng.random((24, 32), dtype=np.float32), np.eye(3), np.eye(4))


def test_round_trips_keep_every_array():
    for body in (frame(),
                 Grasps(np.ones((5, 17)), np.zeros((5, 15), np.float32), np.eye(4), np.array([12.5]),
                        np.ones((5, 10))),
                 Grasps(np.zeros((0, 17)), np.zeros((0, 15), np.float32), np.eye(4), np.array([1.0]),
                        np.zeros((0, 10))),
                 RobotState(np.arange(7.0), np.zeros(7), np.array([0.085])),
                 JointCommand(np.arange(7.0), np.zeros(7), np.zeros(7), np.array([0.0]))):
        header, out = decode(encode(body, seq=42, stamp_ns=123_456_789, frame_id="wrist_cam"))
        assert header.type is body.TYPE and header.seq == 42 and header.stamp_ns == 123_456_789
        assert header.frame_id == "wrist_cam"
        for name, _, _ in body.FIELDS:
            np.testing.assert_array_equal(getattr(out, name), getattr(body, name))
        if isinstance(body, Grasps):   # (0, 10) objects: none measured
            assert (out.objects_or_none is None) == (len(body.grasps) == 0)
    assert RgbdFrame.encoding() == "application/octet-stream;dyngrasp.RgbdFrame/v3"


@pytest.mark.parametrize("corrupt,msg", [
    (lambda b: b[:10], "truncated"),
    (lambda b: b[:-5], "truncated"),
    (lambda b: b + b"x", "trailing"),
    (lambda b: b"XXXX" + b[4:], "magic"),
    (lambda b: b[:4] + (1).to_bytes(2, "little") + b[6:], "version 1"),
    (lambda b: b[:6] + (99).to_bytes(2, "little") + b[8:], "unknown message type"),
])
def test_bad_bytes_are_refused_with_a_reason(corrupt, msg):
    with pytest.raises(MessageError, match=msg):
        decode(corrupt(encode(frame(), 1, 2)))


def test_non_finite_and_misshapen_arrays_are_refused():
    bad = RobotState(np.full(7, np.nan), np.zeros(7), np.array([0.0]))
    with pytest.raises(MessageError, match="NaN"):
        encode(bad, 1, 2)
    with pytest.raises(MessageError, match=r"RgbdFrame.K: shape"):
        encode(RgbdFrame(frame().rgb, frame().depth, np.eye(4), np.eye(4)), 1, 2)
    # A NaN smuggled into the bytes is caught on decoding too.
    raw = bytearray(encode(RobotState(np.zeros(7), np.zeros(7), np.array([0.0])), 1, 2))
    raw[-8:] = np.array([np.nan]).tobytes()
    with pytest.raises(MessageError, match="gripper: contains NaN"):
        decode(bytes(raw))


def test_message_types_are_stable_numbers():
    assert [int(t) for t in MessageType] == [1, 2, 3, 4]


class _Sample:
    """Stands in for a zenoh.Sample: .payload.to_bytes()."""

    def __init__(self, data: bytes):
        self.payload, self._data = self, data

    def to_bytes(self) -> bytes:
        return self._data


def _sample(data: bytes) -> _Sample:
    return _Sample(data)


def test_a_prechecked_inbox_counts_bad_headers_on_arrival_and_decodes_on_take():
    from dyngrasp.service.session import Inbox

    inbox = Inbox(msg.decoder(msg.RobotState), precheck=lambda d: msg.check_header(d, msg.RobotState))
    good = msg.encode(msg.RobotState(np.zeros(7), np.zeros(7), np.array([0.08])), 5, 10, "base")
    inbox(_sample(b"junk"))
    inbox(_sample(msg.encode(msg.JointCommand(np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(1)), 1, 1)))
    assert inbox.malformed == 2 and inbox.take() is None
    inbox(_sample(good))
    inbox(_sample(good))
    assert inbox.overwritten == 1
    header, body = inbox.take()
    assert header.seq == 5 and body.q.shape == (7,)
    inbox(_sample(good[:-3]))                  # header fine, arrays truncated: caught on take
    assert inbox.take() is None and inbox.malformed == 3 and "truncated" in inbox.last_error


def test_fixed_layout_fast_path_writes_and_reads_the_general_layout():
    state = RobotState(np.arange(7.0), -np.arange(7.0), np.array([0.0625]))
    fast = encode(state, 3, 4, "base")
    # float32 arrays miss the fast path: the general path casts them, to the same bytes.
    general = encode(RobotState(*(a.astype(np.float32) for a in (state.q, state.qd, state.gripper))),
                     3, 4, "base")
    assert fast == general
    header, body = decode(fast)
    assert header.seq == 3 and header.frame_id == "base"
    np.testing.assert_array_equal(body.qd, state.qd)
    # A shape off by one in the bytes leaves the fast path and is refused with a reason.
    raw = bytearray(fast)
    raw[len(raw) - 8 - 4] = 2   # gripper's shape (1,) -> (2,)
    with pytest.raises(MessageError, match="truncated in RobotState.gripper"):
        decode(bytes(raw))
