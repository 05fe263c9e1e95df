"""The wrist camera: RGB-D frames with intrinsics and the camera pose at capture time."""

from __future__ import annotations

import os

import mujoco
import numpy as np

from dyngrasp.config import CameraConfig, CameraNoiseConfig
from dyngrasp.perception.frame import RGBDFrame
from sim_fish.gl_rgbd import RGBDRenderer
from sim_fish.noise import L515Noise
from sim_fish.scene import WATER_GROUP

# MuJoCo cameras look along -z with y up; OpenCV looks along +z with y down.
MJCAM_R_CVCAM = np.diag([1.0, -1.0, -1.0])


def intrinsics(cfg: CameraConfig) -> np.ndarray:
    """Pinhole intrinsics of a MuJoCo camera with square pixels and vertical fov fovy."""
    f = (cfg.height_px / 2) / np.tan(np.radians(cfg.fovy_deg) / 2)
    return np.array([[f, 0.0, cfg.width_px / 2 - 0.5], [0.0, f, cfg.height_px / 2 - 0.5],
                     [0.0, 0.0, 1.0]])


def gl_available() -> bool:
    """True when an offscreen OpenGL context can be made (MUJOCO_GL=egl or osmesa)."""
    if os.environ.get("MUJOCO_GL", "").lower() not in ("egl", "osmesa"):
        return False
    try:
        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        mujoco.Renderer(m, 16, 16).close()
        return True
    except Exception:  # noqa: BLE001 - any GL failure means: use the ray caster
        return False


class WristCamera:
    """Renders the `wrist_cam` camera; the GL renderer when available, else mj_multiRay."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, cfg: CameraConfig,
                 noise: CameraNoiseConfig, water_z: float, rng: np.random.Generator):
        self.model, self.data, self.cfg = model, data, cfg
        self.cam_id = model.camera("wrist_cam").id
        # Rays start inside the camera's own housing: exclude the body it is mounted on (the
        # camera sits below the gripper housing, so nothing else of that body is in view).
        self._mount_body = int(model.cam_bodyid[self.cam_id])
        self.K = intrinsics(cfg)
        self.water_z = water_z
        self.noise = L515Noise(noise, rng)
        mode = cfg.renderer
        if mode == "auto":
            mode = "gl" if gl_available() else "raycast"
        self.mode = mode
        self._renderer = None
        if mode == "gl":
            opt = mujoco.MjvOption()
            opt.geomgroup[WATER_GROUP] = 0
            opt.sitegroup[:] = 0  # sites are markers, not surfaces
            self._renderer = RGBDRenderer(model, self.cam_id, cfg.height_px, cfg.width_px, opt)
        else:
            u, v = np.meshgrid(np.arange(cfg.width_px), np.arange(cfg.height_px))
            rays = np.stack([(u - self.K[0, 2]) / self.K[0, 0], (v - self.K[1, 2]) / self.K[1, 1],
                             np.ones_like(u, dtype=float)], axis=-1).reshape(-1, 3)
            self._rays_cv = rays  # z = 1: the ray length along z is the planar depth
            self._groups = np.ones(6, dtype=np.uint8)
            self._groups[WATER_GROUP] = 0
            n = rays.shape[0]
            self._geomid = np.zeros(n, dtype=np.int32)
            self._dist = np.zeros(n)
            self._normal = np.zeros(3 * n)

    def world_T_cam(self) -> np.ndarray:
        """Camera optical frame (OpenCV) in the world frame, from the simulated arm's state."""
        T = np.eye(4)
        T[:3, :3] = self.data.cam_xmat[self.cam_id].reshape(3, 3) @ MJCAM_R_CVCAM
        T[:3, 3] = self.data.cam_xpos[self.cam_id]
        return T

    def _render_rays(self, world_T_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h, w = self.cfg.height_px, self.cfg.width_px
        R = world_T_cam[:3, :3]
        dirs = self._rays_cv @ R.T
        norms = np.linalg.norm(dirs, axis=1, keepdims=True)
        unit = (dirs / norms).ravel()
        mujoco.mj_multiRay(self.model, self.data, world_T_cam[:3, 3].copy(), unit, self._groups, 1,
                           self._mount_body, self._geomid, self._dist, self._normal, unit.size // 3,
                           self.cfg.max_range_m * 2)
        hit = self._geomid >= 0
        depth = np.where(hit, self._dist / norms[:, 0], 0.0).astype(np.float32)
        rgba = self.model.geom_rgba[np.maximum(self._geomid, 0), :3]
        shade = np.abs((self._normal.reshape(-1, 3) * unit.reshape(-1, 3)).sum(1))
        rgb = np.where(hit[:, None], rgba * (0.35 + 0.65 * shade[:, None]), 0.1)
        return (np.clip(rgb, 0, 1) * 255).astype(np.uint8).reshape(h, w, 3), depth.reshape(h, w)

    def capture(self, stamp_ns: int) -> RGBDFrame:
        """One noisy RGB-D frame of the current simulation state."""
        world_T_cam = self.world_T_cam()
        rgb, depth = (self._renderer.render(self.data) if self.mode == "gl"
                      else self._render_rays(world_T_cam))
        depth[(depth < self.cfg.min_range_m) | (depth > self.cfg.max_range_m)] = 0.0
        below = self._below_water(depth, world_T_cam)
        noisy = self.noise.apply(depth, self.K, below)
        noisy[(noisy < self.cfg.min_range_m) | (noisy > self.cfg.max_range_m)] = 0.0
        return RGBDFrame(rgb, noisy, self.K.copy(), world_T_cam, int(stamp_ns))

    def _below_water(self, depth: np.ndarray, world_T_cam: np.ndarray) -> np.ndarray:
        """Pixels whose surface point lies more than 5 mm under the water surface."""
        h, w = depth.shape
        v = np.arange(h)[:, None]
        u = np.arange(w)[None, :]
        # z_world of each pixel's point, linear in depth: z = t_z + depth * (R[2] . ray_cv)
        R = world_T_cam[:3, :3]
        ray_z = (R[2, 0] * (u - self.K[0, 2]) / self.K[0, 0] + R[2, 1] * (v - self.K[1, 2])
                 / self.K[1, 1] + R[2, 2])
        z_world = world_T_cam[2, 3] + depth * ray_z
        return (depth > 0) & (z_world < self.water_z - 0.005)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
