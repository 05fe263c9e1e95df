"""Grasp-success detector: a fish is caught when it is >= 5 cm above the water surface in the
grasp, continuously for >= 1 s. In the grasp: both pads touch it, or it touches one and a fish
beside it the other (two fish lifted side by side in one close)."""

from __future__ import annotations

import mujoco
import numpy as np

from sim_fish.fish import FishSchool


class CatchDetector:
    """Watches pad contacts and fish heights; `update` returns the fish caught on this call."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, school: FishSchool,
                 water_z: float, min_height_m: float = 0.05, hold_s: float = 1.0):
        self.model, self.data, self.school = model, data, school
        self.pads = (model.geom("pad_left").id, model.geom("pad_right").id)
        self.water_z, self.min_height_m, self.hold_s = water_z, min_height_m, hold_s
        self._held_since = np.full(school.n, np.nan)
        self.caught = np.zeros(school.n, dtype=bool)

    def touching(self) -> tuple[set[int], set[int]]:
        """Fish ids in contact with the left and with the right pad."""
        d = self.data
        geom_to_fish = {int(g): i for i, g in enumerate(self.school.geom_ids)}
        left, right = set(), set()
        for k in range(d.ncon):
            g1, g2 = int(d.contact.geom1[k]), int(d.contact.geom2[k])
            for pad, other in ((g1, g2), (g2, g1)):
                fish = geom_to_fish.get(other)
                if fish is None:
                    continue
                if pad == self.pads[0]:
                    left.add(fish)
                elif pad == self.pads[1]:
                    right.add(fish)
        return left, right

    def held(self) -> set[int]:
        """Fish in the grasp right now: touching a pad while both pads touch fish."""
        left, right = self.touching()
        return left | right if left and right else set()

    def update(self, now_s: float) -> list[int]:
        held = self.held()
        new = []
        for i in range(self.school.n):
            if self.caught[i]:
                continue
            bottom = self.data.xpos[self.school.body_ids[i], 2] - self.school.half_sizes[i, 2]
            if i in held and bottom >= self.water_z + self.min_height_m:
                if np.isnan(self._held_since[i]):
                    self._held_since[i] = now_s
                elif now_s - self._held_since[i] >= self.hold_s:
                    self.caught[i] = True
                    new.append(i)
            else:
                self._held_since[i] = np.nan
        return new
