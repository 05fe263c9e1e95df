"""Where the tracked object is: the centre, long-axis yaw and speed along its axis of the object
a tracked grasp lies on, measured each frame for the predictor (base frame).

A single grasp slides along a moving body from frame to frame, so the controller measures the
object instead: the cloud segment the grasp lies on (from perception, `perception/objects.py`),
or, when perception reports none or the segment is round, the grasps connected to it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from dyngrasp.config import ControllerConfig
from dyngrasp.control.centring import (lies_along, long_axis_yaw, mean_yaw, object_grasps,
                                      seen_end_speed)
from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.object_row import ObjectRow


@dataclass(frozen=True)
class ObjectMeasurement:
    """One frame's measurement of the tracked object (base frame): its centre (m), long-axis
    yaw (rad, modulo a half turn) and, when two close frames' segments give it, its speed
    along the axis (m/s, unit horizontal axis)."""

    centre: np.ndarray
    yaw: float
    speed: tuple[float, np.ndarray] | None


class TargetEstimator:
    """Measures a track's object frame after frame; `reset` at a new track."""

    def __init__(self, cfg: ControllerConfig):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self._lengths: deque[float] = deque(maxlen=5)       # the object's length, uncut views
        self._segment: tuple[float, np.ndarray] | None = None   # (stamp, row) last measured on

    def measure(self, grasps: GraspGroup, idx: int, objects: np.ndarray | None,
                stamp_s: float) -> ObjectMeasurement:
        """Grasp idx's object in this frame: its cloud segment's centre (at the grasp's height:
        the segment is the object's visible top) and axis when the segment is elongated, else
        the grasps connected to it. A segment centre farther than object_radius_m from the
        grasp is of objects touching each other (two fish side by side): the grasps measure
        it then."""
        g = grasps.translations[idx]
        segment = None
        if objects is not None and np.isfinite(objects[idx, :3]).all() \
                and np.hypot(*(objects[idx, :2] - g[:2])) <= self.cfg.object_radius_m:
            segment = objects[idx]
            if lies_along(segment):
                axis = segment[3:6]
                centre = self._seen_centre(ObjectRow(segment))
                return ObjectMeasurement(np.array([*centre[:2], g[2]]), float(np.arctan2(axis[1], axis[0])),
                                         self._speed(stamp_s, segment))
        self._speed(stamp_s, None)
        own = object_grasps(grasps.translations, idx, self.cfg.object_link_m, self.cfg.object_radius_m)
        if segment is not None:   # a round segment: its centre, the grasps' yaw
            return ObjectMeasurement(np.array([*segment[:2], g[2]]), grasps_yaw(grasps, own), None)
        axis = long_axis_yaw(grasps.translations[own])
        return ObjectMeasurement(grasps.translations[own].mean(axis=0),
                                 grasps_yaw(grasps, own) if axis is None else axis, None)

    @property
    def length_m(self) -> float | None:
        """The object's length from this track's uncut views (median), None before one."""
        return float(np.median(self._lengths)) if self._lengths else None

    def _speed(self, stamp_s: float, segment: np.ndarray | None):
        """The object's speed along its axis from this segment and the last one it was measured
        on, when the frames are close enough in time to be the same object's (else None)."""
        last, self._segment = self._segment, None if segment is None else (stamp_s, segment)
        if segment is None or last is None or stamp_s - last[0] > self.cfg.speed_max_gap_s:
            return None
        return seen_end_speed(last[1], segment, stamp_s - last[0])

    def _seen_centre(self, segment: ObjectRow) -> np.ndarray:
        """An elongated segment's centre: its centroid, or, with one end cut by the edge of
        view, half the object's length (median of this track's uncut views, which this
        records) back from the end that is seen."""
        centre = segment.centre
        if not self.cfg.object_seen_end or not segment.has_ends:
            return centre
        (lo, hi), (cut_lo, cut_hi) = segment.extent, segment.cut
        if not cut_lo and not cut_hi:
            self._lengths.append(hi - lo)
            return centre
        if cut_lo == cut_hi or not self._lengths:
            return centre
        half = 0.5 * float(np.median(self._lengths))
        along = min(hi - half, 0.0) if cut_lo else max(lo + half, 0.0)
        return centre + along * segment.axis


def grasps_yaw(grasps: GraspGroup, own: np.ndarray) -> float:
    """The grasps' mean tool yaw modulo a half turn (TCP x is minus the grasp's height axis)."""
    R = grasps.rotation_matrices[own]
    return mean_yaw(np.arctan2(-R[:, 1, 2], -R[:, 0, 2]), grasps.scores[own])
