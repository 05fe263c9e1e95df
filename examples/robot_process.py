"""The smallest robot process a cell accepts: what a real arm's bridge must do over Zenoh.

    python examples/robot_process.py [--endpoint tcp/127.0.0.1:7447] [--seconds 10]
    dyngrasp control                 # in another terminal: the controller drives this "robot"

It joins the cell at its endpoint (where the controller daemon, the rendezvous, listens; with
`service.rendezvous: robot` it would listen there itself), declares the `robot` liveliness token, publishes RobotState
at 500 Hz (stamps from its own clock), applies each JointCommand and holds where it is when
commands are older than 50 ms. A real bridge would also publish wrist frames (RgbdFrame on
camera/<cam>/rgbd, base_T_cam from the encoders at capture) and drive a real gripper. Here the
"arm" follows the commanded positions exactly.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.service import messages as msg
from dyngrasp.service.keys import CellKeys
from dyngrasp.service.session import Inbox, open_session


def main(endpoint: str, seconds: float) -> None:
    cfg = CellConfig()
    service = cfg.service.model_copy(update={"endpoint": endpoint})
    keys = CellKeys(cfg.name, service.camera)
    session = open_session(service, listen=service.rendezvous == "robot", robot=cfg.name,
                           user="robot", node=True)
    commands = Inbox(msg.decoder(msg.JointCommand))
    sub = session.declare_subscriber(keys.robot_command, commands)
    pub = session.declare_publisher(keys.robot_state, encoding=msg.RobotState.encoding(), express=True)
    token = session.liveliness().declare_token(keys.alive("robot"))
    q, gripper = np.array(cfg.robot.q_ready), cfg.robot.gripper.max_width_m
    qd, last_cmd, period = np.zeros(7), -np.inf, 1.0 / service.state_rate_hz
    start = time.monotonic()
    try:
        for seq in range(int(seconds / period)):
            now = seq * period
            got = commands.take()
            if got is not None:
                _, cmd = got
                q, qd, gripper, last_cmd = cmd.q.copy(), cmd.qd.copy(), float(cmd.gripper[0]), now
            elif now - last_cmd > service.command_stale_s:
                qd = np.zeros(7)                       # the watchdog: hold where we are
            pub.put(msg.encode(msg.RobotState(q, qd, np.array([gripper])), seq, int(now * 1e9), "base"))
            time.sleep(max(0.0, start + now + period - time.monotonic()))
    finally:
        token.undeclare()
        sub.undeclare()
        session.close()
    print(f"robot: {commands.received} commands applied, {commands.malformed} malformed")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--endpoint", default=CellConfig().service.endpoint)
    p.add_argument("--seconds", type=float, default=10.0)
    a = p.parse_args()
    main(a.endpoint, a.seconds)
