"""The jaws as the controller commands them: the opening (m), a close or a release under way,
and how long until the pads meet a target of a given width."""

from __future__ import annotations

from dyngrasp.config import GripperConfig

__all__ = ["JawsCommand"]

_SETTLE_S = 0.1    # a close counts as done this long after the stroke's travel time
_RELEASE_S = 0.4   # a release counts as done this long after it was commanded


class JawsCommand:
    """What the gripper was last told; the controller asks it when a close or release is done."""

    def __init__(self, gripper: GripperConfig):
        self.gripper = gripper
        self.opening_m = gripper.max_width_m
        self.closing = self.releasing = False
        self.close_started_s = self.release_started_s = 0.0
        self.close_from_m = gripper.max_width_m   # the opening the close started from

    def close(self, now_s: float) -> None:
        self.closing = True
        self.close_started_s, self.close_from_m = now_s, self.opening_m

    def close_done(self, now_s: float) -> bool:
        return self.closing and \
            now_s - self.close_started_s >= self.gripper.travel_time_s(self.close_from_m, 0.0) + _SETTLE_S

    def contact_s(self, width_m: float) -> float:
        """When the pads of the close under way meet a body width_m wide."""
        return self.close_started_s + self.gripper.contact_travel_s(self.close_from_m, width_m)

    def release(self, now_s: float) -> None:
        self.releasing = True
        self.release_started_s = now_s

    def release_done(self, now_s: float) -> bool:
        return self.releasing and now_s - self.release_started_s > _RELEASE_S

    def stop(self) -> None:
        """Forget a close or release under way (the gripper is left as it is)."""
        self.closing = self.releasing = False

    def commanded(self, action: str | None, opening_m: float) -> None:
        """After a tick: the opening the gripper was told, "close" -> 0, "open" -> full,
        no action -> opening_m (what the controller holds it at)."""
        if action == "close":
            self.opening_m = 0.0
        elif action == "open":
            self.opening_m = self.gripper.max_width_m
        else:
            self.opening_m = opening_m
