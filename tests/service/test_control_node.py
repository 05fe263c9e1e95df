"""The control node's loop: a robot state is answered even while Algorithm 1 is busy."""

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.service import messages as msg
from dyngrasp.service.control_node import ControlNode
from dyngrasp.service.session import open_session
from tests.service.cell import free_endpoint


def _state(cfg, seq: int, t_s: float):
    q = np.array(cfg.robot.q_ready)
    return msg.Header(msg.MessageType.ROBOT_STATE, seq, int(t_s * 1e9), "base"), \
        msg.RobotState(q, np.zeros(7), np.array([cfg.robot.gripper.max_width_m]))


def test_a_tick_that_finds_algorithm_1_busy_servos_on_and_answers():
    cfg = CellConfig()
    cfg = cfg.model_copy(update={"service": cfg.service.model_copy(update={"endpoint": free_endpoint()})})
    session = open_session(cfg.service, listen=True, robot=cfg.name, user="control", node=True)
    node = ControlNode(cfg, session)
    sent = []
    node._publish_command = lambda header, q, qd, qdd, width=None: sent.append((header.seq, q))
    try:
        dt = node.servo.dt_s
        node._tick(*_state(cfg, 0, 1.0))             # first contact: seeds the servo
        with node._lock:                              # a frame being taken in
            node._tick(*_state(cfg, 1, 1.0 + dt))
            node._tick(*_state(cfg, 3, 1.0 + 3 * dt))
        node._tick(*_state(cfg, 4, 1.0 + 4 * dt))
        assert [s for s, _ in sent] == [0, 1, 3, 4]   # every state answered
        assert node.servo_stats["servo_only_ticks"] == 2
        assert node.servo_stats["states_skipped"] == 1
        assert all(np.isfinite(q).all() for _, q in sent)
    finally:
        node.shutdown()
        session.close()
