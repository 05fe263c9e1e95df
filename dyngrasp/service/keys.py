"""Key expressions of one cell: everything lives under `dyngrasp/<robot>/` (docs/service.md)."""

from __future__ import annotations

from dataclasses import dataclass

COMPONENTS = ("robot", "perceive", "control")   # liveliness tokens and Zenoh users
COMMANDS = ("activate", "deactivate", "home", "stop")


@dataclass(frozen=True)
class CellKeys:
    """The key expressions of the cell named `robot`, with camera `camera`."""

    robot: str
    camera: str = "wrist"

    @property
    def prefix(self) -> str:
        return f"dyngrasp/{self.robot}"

    @property
    def rgbd(self) -> str:
        return f"{self.prefix}/camera/{self.camera}/rgbd"

    @property
    def camera_trigger(self) -> str:
        """Asks the camera for one frame (`robot.camera.trigger: perception`); the payload is empty."""
        return f"{self.prefix}/camera/{self.camera}/trigger"

    @property
    def grasps(self) -> str:
        return f"{self.prefix}/perception/grasps"

    @property
    def perception_status(self) -> str:
        return f"{self.prefix}/perception/status"

    @property
    def robot_state(self) -> str:
        return f"{self.prefix}/robot/state"

    @property
    def robot_command(self) -> str:
        return f"{self.prefix}/robot/command"

    @property
    def status(self) -> str:
        return f"{self.prefix}/controller/status"

    @property
    def events(self) -> str:
        return f"{self.prefix}/controller/events"

    @property
    def config(self) -> str:
        return f"{self.prefix}/controller/config"

    def command(self, name: str) -> str:
        return f"{self.prefix}/controller/cmd/{name}"

    @property
    def truth(self) -> str:
        """Simulator ground truth, for the `oracle` perception baseline and evaluation only."""
        return f"{self.prefix}/sim/truth"

    @property
    def sim_events(self) -> str:
        return f"{self.prefix}/sim/events"

    def alive(self, component: str) -> str:
        return f"{self.prefix}/alive/{component}"
