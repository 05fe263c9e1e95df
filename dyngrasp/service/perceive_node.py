"""`dyngrasp perceive`: the perception node. Newest wrist frame in, grasps out.

Frames that arrive while a frame is being processed are overwritten (newest only, counted).
With `robot.camera.trigger: perception` the node asks the camera for each frame when it is
ready for it (and again when none came within `RETRIGGER_S` and 1.5 camera periods), so it
never reads a frame that waited for it.
`--perception oracle` is the ground-truth baseline: it also reads `sim/truth`, which only a
simulated cell publishes.
"""

from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np
import zenoh

from dyngrasp.config import CellConfig
from dyngrasp.perception.factory import make_perception
from dyngrasp.perception.frame import RGBDFrame
from dyngrasp.perception.object_row import OBJECT_DIM
from dyngrasp.service import messages as msg
from dyngrasp.service.keys import CellKeys
from dyngrasp.service.session import JSON, Inbox, to_json

RETRIGGER_S = 0.1   # no frame this long after asking: ask again (a lost trigger, a camera restart)
RETRIGGER_PERIODS = 1.5   # ... and at least this many camera periods (a slow camera is not lost)


class PerceiveNode:
    def __init__(self, cfg: CellConfig, session: zenoh.Session):
        self.cfg, self.session = cfg, session
        self.keys = k = CellKeys(cfg.name, cfg.service.camera)
        self.stop = threading.Event()
        self.frames = Inbox(msg.decoder(msg.RgbdFrame))
        self.truth = None
        if cfg.controller.perception == "oracle":
            # The baseline reads what only a simulated cell publishes (imported only for it).
            from sim_fish.truth import TruthFeed  # noqa: PLC0415

            self.truth = TruthFeed()
        self.perception = make_perception(cfg, self.truth)
        self._subs = [session.declare_subscriber(k.rgbd, self.frames)]
        if self.truth is not None:
            self._subs.append(session.declare_subscriber(k.truth, self.truth))
        self._pub = session.declare_publisher(k.grasps, encoding=msg.Grasps.encoding(),
                                              congestion_control=zenoh.CongestionControl.DROP)
        self._pub_status = session.declare_publisher(k.perception_status, encoding=JSON)
        self._trigger = None
        if cfg.robot.camera.trigger == "perception":
            # Tiny and rare: a dropped trigger would cost a retrigger wait, so it is never dropped.
            self._trigger = session.declare_publisher(k.camera_trigger, express=True,
                                                      congestion_control=zenoh.CongestionControl.BLOCK,
                                                      priority=zenoh.Priority.INTERACTIVE_HIGH)
        self._retrigger_s = max(RETRIGGER_S, RETRIGGER_PERIODS / cfg.robot.camera.rate_hz)
        self._token = session.liveliness().declare_token(k.alive("perceive"))
        self.published = self.no_truth = self.triggers = self.unasked = 0
        self._compute_ms: deque[float] = deque(maxlen=100)

    def status(self) -> dict:
        """Frames in (dropped: overwritten by a newer one before they were processed), grasps out."""
        f = self.frames.health()
        return {"perception": self.perception.name, "frames": f["received"], "dropped": f["overwritten"],
                "malformed": f["malformed"], "last_error": f["last_error"], "published": self.published,
                "no_grasp": getattr(self.perception, "no_grasp_frames", 0), "no_truth": self.no_truth,
                "truth_malformed": self.truth.malformed if self.truth is not None else 0,
                "triggers": self.triggers, "unasked": self.unasked,
                "compute_ms_p50": float(np.median(self._compute_ms)) if self._compute_ms else None}

    def _ask_for_frame(self, drop_waiting: bool = True) -> None:
        """Ask the camera for a frame; `drop_waiting`: a frame already here came before it was
        asked for (too old) and is dropped, counted."""
        if drop_waiting and self.frames.take() is not None:
            self.unasked += 1
        self._trigger.put(b"")
        self.triggers += 1
        self._asked_at = time.monotonic()

    def run(self) -> None:
        next_status = 0.0
        if self._trigger is not None:
            self._ask_for_frame()
        while not self.stop.is_set():
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + 1.0
                self._pub_status.put(to_json(self.status()))
            got = self.frames.wait(self._retrigger_s)
            if got is None:
                if self._trigger is not None and time.monotonic() - self._asked_at >= self._retrigger_s:
                    # A frame that lands now answers the last trigger: keep it for the next wait.
                    self._ask_for_frame(drop_waiting=False)
                continue
            header, f = got
            if self.perception.name == "oracle" and not self.truth.select(header.stamp_ns):
                time.sleep(0.002)        # truth is published just before its frame
                if not self.truth.select(header.stamp_ns):
                    self.no_truth += 1
                    if self._trigger is not None:
                        self._ask_for_frame()
                    continue
            t0 = time.perf_counter()
            result = self.perception.detect(RGBDFrame(f.rgb, f.depth, f.K, f.base_T_cam, header.stamp_ns))
            compute_ms = 1e3 * (time.perf_counter() - t0)
            if self._trigger is not None:
                self._ask_for_frame()     # the next frame renders while this one is sent
            self._compute_ms.append(compute_ms)
            g = result.grasps
            objects = result.objects
            if objects is None or not np.isfinite(objects).all():   # receivers refuse non-finite
                objects = np.zeros((0, OBJECT_DIM))
            self._pub.put(msg.encode(msg.Grasps(g.grasp_group_array, result.features.astype(np.float32),
                                                result.base_T_cam, np.array([compute_ms]), objects),
                                     header.seq, header.stamp_ns, header.frame_id))
            self.published += 1

    def close(self) -> None:
        self._token.undeclare()
        for s in self._subs:
            s.undeclare()
