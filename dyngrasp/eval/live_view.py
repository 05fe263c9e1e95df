"""`--rerun [FILE.rrd]`: the episode in Rerun (rerun-sdk, an optional extra).

Logged on the `sim_time` timeline, base frame: the wrist point cloud, the top grasps coloured
by score (red low, green high), the tracked target, the predicted grasp and the pre-grasp
pose, the TCP path, and the controller's state.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dyngrasp.exceptions import DyngraspError
from dyngrasp.perception.cloud import back_project

TOP_GRASPS = 20
TCP_PATH_PERIOD_S = 0.05


def _rerun():
    try:
        import rerun as rr
    except ImportError:
        raise DyngraspError("--rerun needs the rerun-sdk package: pip install 'dyngrasp[rerun]'") from None
    return rr


class LiveView:
    """Records to `path` (.rrd) or, with path None, streams to a Rerun viewer it spawns."""

    def __init__(self, path: Path | None, name: str = "dyngrasp"):
        self.rr = rr = _rerun()
        self.rec = rr.RecordingStream(name)
        if path is None:
            self.rec.spawn()
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(path)
        self._tcp_path: list[np.ndarray] = []
        self._next_tcp_s = 0.0
        self._state = None

    def _at(self, t: float) -> None:
        self.rec.set_time("sim_time", duration=t)

    def frame(self, t: float, frame, grasps_base) -> None:
        """One wrist frame (every 4th pixel of its cloud) and the grasps found on it."""
        rr = self.rr
        self._at(t)
        depth = frame.depth[::4, ::4]
        K = frame.K.copy()
        K[:2] /= 4
        valid = depth > 0
        pts = back_project(depth, K)[valid]
        T = frame.base_T_cam
        self.rec.log("world/cloud", rr.Points3D(pts @ T[:3, :3].T + T[:3, 3],
                                                colors=frame.rgb[::4, ::4][valid], radii=0.002))
        g = grasps_base[:TOP_GRASPS] if len(grasps_base) else grasps_base
        if len(g):
            s = g.scores / max(float(g.scores.max()), 1e-9)
            colours = np.column_stack([255 * (1 - s), 255 * s, np.full(len(s), 40)]).astype(np.uint8)
            approach = g.rotation_matrices[:, :, 0] * 0.04
            self.rec.log("world/grasps", rr.Arrows3D(origins=g.translations - approach, vectors=approach,
                                                     colors=colours, radii=0.002))
        else:
            self.rec.log("world/grasps", rr.Clear(recursive=False))

    def controller(self, t: float, state: str, tcp_xyz: np.ndarray, target_xyz, predicted_xyz,
                   pregrasp_xyz) -> None:
        rr = self.rr
        if t < self._next_tcp_s and state == self._state:
            return
        self._next_tcp_s = t + TCP_PATH_PERIOD_S
        self._at(t)
        self._tcp_path.append(np.asarray(tcp_xyz, dtype=float))
        self.rec.log("world/tcp_path", rr.LineStrips3D([np.array(self._tcp_path[-400:])], radii=0.0015))
        for name, p, colour in (("target", target_xyz, (230, 30, 30)), ("predicted", predicted_xyz, (40, 120, 240)),
                                ("pregrasp", pregrasp_xyz, (240, 200, 40))):
            entity = f"world/{name}"
            if p is None:
                self.rec.log(entity, rr.Clear(recursive=False))
            else:
                self.rec.log(entity, rr.Points3D([p], colors=[colour], radii=0.008))
        if state != self._state:
            self._state = state
            self.rec.log("controller/state", rr.TextLog(state))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
