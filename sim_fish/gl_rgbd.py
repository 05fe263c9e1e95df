"""One-pass offscreen RGB-D rendering of a MuJoCo camera (colour and metric depth together)."""

from __future__ import annotations

import mujoco
import numpy as np


class RGBDRenderer:
    """Renders a fixed model camera once per frame and reads colour and depth from that pass.

    mujoco.Renderer renders twice for RGB and depth; on a software GL the pass is most of a
    frame's cost. Depth is metric planar depth (m) along the optical axis, far plane where
    nothing was hit.
    """

    def __init__(self, model: mujoco.MjModel, cam_id: int, height: int, width: int,
                 option: mujoco.MjvOption):
        self._gl = None   # close() and __del__ stay safe if the context cannot be made
        self.model, self.option = model, option
        self.height, self.width = height, width
        self._gl = mujoco.GLContext(width, height)
        self._gl.make_current()
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
        self._con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = cam_id
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._z = np.empty((height, width), dtype=np.float32)
        # Reverse-Z perspective depth -> metric, as mujoco.Renderer does (float32 constants,
        # float64 arithmetic).
        extent = model.stat.extent
        near = np.float32(model.vis.map.znear * extent)
        far = np.float32(model.vis.map.zfar * extent)
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        self._c = float(np.float32(-0.5) * c - np.float32(0.5))
        self._d = float(np.float32(-0.5) * d)

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(rgb uint8 HxWx3, depth float32 HxW in m), rows top to bottom."""
        if self._gl is None:
            raise RuntimeError("render called after close")
        self._gl.make_current()
        mujoco.mjv_updateScene(self.model, data, self.option, None, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._con)
        mujoco.mjr_readPixels(self._rgb, self._z, self._rect, self._con)
        # GL rows run bottom to top.
        rgb = self._rgb[::-1].copy()
        depth = (self._d / (self._z[::-1].astype(np.float64) + self._c)).astype(np.float32)
        return rgb, depth

    def close(self) -> None:
        if self._gl is not None:
            with self._gl.as_current():
                self._con.free()
            self._gl.free()
            self._gl = None

    def __del__(self) -> None:
        self.close()
