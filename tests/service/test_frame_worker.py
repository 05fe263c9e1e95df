"""The robot process's camera thread: closing it waits for the frame it is rendering."""

import threading

import pytest

from dyngrasp.config import CellConfig
from dyngrasp.service.sim_node import FrameWorker
from sim_fish.tank import FishTank


def test_close_waits_for_the_frame_in_flight_and_says_when_it_cannot():
    cfg = CellConfig.model_validate({"sim": {"fish": {"count": 1}}})
    tank = FishTank(cfg, seed=0)
    rendering, release, published = threading.Event(), threading.Event(), []

    def slow_publish(seq, stamp_ns, truth, frame):   # a render starved of CPU
        rendering.set()
        release.wait(30)
        published.append(seq)

    frames = FrameWorker(tank, slow_publish)
    try:
        assert frames.offer(0, 0)
        assert not frames.offer(1, 1) and frames.skipped == 1   # the last frame is not done
        assert rendering.wait(30)
        with pytest.raises(RuntimeError, match="did not finish"):
            frames.close(patience_s=0.3)   # never returns as if the thread had ended
        assert published == []
        release.set()
        frames.close()
        assert published == [0] and not frames._thread.is_alive()
    finally:
        release.set()
        tank.close()
