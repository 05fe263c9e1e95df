"""Ground truth of the simulated tank. For evaluation, labels and `oracle` baselines only:
nothing in the product path (perception, association, control) may read it."""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import mujoco
import numpy as np

from dyngrasp.exceptions import MessageError
from dyngrasp.service.session import from_json
from sim_fish.fish import FishSchool
from sim_fish.scene import fish_shape


@dataclass(frozen=True)
class FishState:
    """One fish in the world frame: pose (4x4), linear velocity (m/s), yaw rate (rad/s)."""

    fish_id: int
    shape: str
    half_size: tuple[float, float, float]
    world_T_fish: np.ndarray
    velocity: np.ndarray
    yaw_rate: float
    submerged: float
    caught: bool


class GroundTruth:
    """Read-only view of the fish for evaluation and oracles."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, school: FishSchool):
        self._model, self._data, self._school = model, data, school

    def fish(self) -> list[FishState]:
        d, s = self._data, self._school
        out = []
        for i in range(s.n):
            bid = s.body_ids[i]
            T = np.eye(4)
            T[:3, :3] = d.xmat[bid].reshape(3, 3)
            T[:3, 3] = d.xpos[bid]
            dof = s.dof_adr[i]
            w_world = T[:3, :3] @ d.qvel[dof + 3:dof + 6]
            out.append(FishState(i, fish_shape(i).name, fish_shape(i).half_size, T,
                                 d.qvel[dof:dof + 3].copy(), float(w_world[2]),
                                 float(s.submerged[i]), not bool(s.active[i])))
        return out

    def segmentation_geom_ids(self) -> dict[int, int]:
        """fish id -> its body geom id (to read segmentation images)."""
        return {i: int(g) for i, g in enumerate(self._school.geom_ids)}


def truth_to_json(fish: list[FishState]) -> list[dict]:
    """Fish states as JSON-ready dicts (what the sim publishes for `oracle` perception)."""
    return [{"fish_id": f.fish_id, "shape": f.shape, "half_size": list(f.half_size),
             "world_T_fish": f.world_T_fish.tolist(), "velocity": f.velocity.tolist(),
             "yaw_rate": f.yaw_rate, "submerged": f.submerged, "caught": f.caught} for f in fish]


class TruthSnapshot:
    """Ground truth received over the wire, read like `GroundTruth` (oracle baselines only)."""

    def __init__(self, fish: list[dict]):
        self._fish = [FishState(int(d["fish_id"]), str(d["shape"]), tuple(d["half_size"]),
                                np.asarray(d["world_T_fish"], dtype=float),
                                np.asarray(d["velocity"], dtype=float), float(d["yaw_rate"]),
                                float(d["submerged"]), bool(d["caught"])) for d in fish]

    def fish(self) -> list[FishState]:
        return self._fish


class TruthFeed:
    """The last few `sim/truth` snapshots by stamp; `fish()` reads the one `select`ed."""

    def __init__(self, keep: int = 8):
        self._by_stamp: OrderedDict[int, list[dict]] = OrderedDict()
        self._keep, self._lock = keep, threading.Lock()
        self._current = TruthSnapshot([])
        self.malformed = 0

    def __call__(self, sample) -> None:
        """A zenoh Sample of `sim/truth` (malformed ones are counted and dropped)."""
        try:
            d = from_json(sample.payload.to_bytes())
            stamp, fish = int(d["stamp_ns"]), list(d["fish"])
        except (MessageError, KeyError, TypeError, ValueError):
            self.malformed += 1
            return
        with self._lock:
            self._by_stamp[stamp] = fish
            while len(self._by_stamp) > self._keep:
                self._by_stamp.popitem(last=False)

    def select(self, stamp_ns: int) -> bool:
        with self._lock:
            fish = self._by_stamp.get(stamp_ns)
        if fish is None:
            return False
        self._current = TruthSnapshot(fish)
        return True

    def fish(self):
        return self._current.fish()
