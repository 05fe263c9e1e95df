"""MJCF of the cell: the arm (included from robots/), a water tank with robot fish, a drop bin.

The simulated cell's world frame is the arm's base frame (the arm file keeps its base at the
origin for Pinocchio), so tank, fish and targets share one frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dyngrasp.config import CellConfig
from robots import mjcf_path


@dataclass(frozen=True)
class FishShape:
    """Body half-sizes (m) and colour of one kind of robot fish."""

    name: str
    half_size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


# Three kinds, 8-12 cm long; a school repeats them so identical pairs always exist.
FISH_SHAPES = (
    FishShape("clownfish", (0.045, 0.013, 0.020), (1.0, 0.45, 0.05, 1.0)),
    FishShape("bluetang", (0.052, 0.012, 0.024), (0.1, 0.35, 0.95, 1.0)),
    FishShape("goldfish", (0.060, 0.015, 0.022), (0.98, 0.85, 0.15, 1.0)),
)

WATER_GROUP = 3  # geom group of the water volume: drawn in videos, never seen by the depth camera


def fish_shape(index: int) -> FishShape:
    """Shape of fish number `index` in a school (cycles through FISH_SHAPES)."""
    return FISH_SHAPES[index % len(FISH_SHAPES)]


def _box(name: str, center, half, rgba="0.75 0.8 0.85 1") -> str:
    c = " ".join(f"{v:.4f}" for v in center)
    h = " ".join(f"{v:.4f}" for v in half)
    return f'<geom name="{name}" type="box" pos="{c}" size="{h}" rgba="{rgba}"/>'


def container_geoms(prefix: str, cx: float, cy: float, sx: float, sy: float, floor_z: float,
               height: float, wall: float = 0.01, rgba: str = "0.75 0.8 0.85 1") -> list[str]:
    """Floor and four walls of an open box with inner size sx x sy (m)."""
    hz = height / 2
    zc = floor_z + hz
    return [
        _box(f"{prefix}_floor", (cx, cy, floor_z - wall), (sx / 2 + wall, sy / 2 + wall, wall), rgba),
        _box(f"{prefix}_wall_x0", (cx - sx / 2 - wall, cy, zc), (wall, sy / 2 + 2 * wall, hz), rgba),
        _box(f"{prefix}_wall_x1", (cx + sx / 2 + wall, cy, zc), (wall, sy / 2 + 2 * wall, hz), rgba),
        _box(f"{prefix}_wall_y0", (cx, cy - sy / 2 - wall, zc), (sx / 2, wall, hz), rgba),
        _box(f"{prefix}_wall_y1", (cx, cy + sy / 2 + wall, zc), (sx / 2, wall, hz), rgba),
    ]


def fish_body_xml(i: int, pos: np.ndarray, yaw: float, friction: float,
                  colors: list | None = None) -> str:
    """A free-floating, neutrally buoyant fish (gravcomp 1 = buoyancy; rewritten at run time);
    `colors` (RGB per kind, cycled) repaint the kinds."""
    s = fish_shape(i)
    a, b, c = s.half_size
    rgb = s.rgba[:3] if colors is None else colors[(i % len(FISH_SHAPES)) % len(colors)]
    rgba = " ".join(str(v) for v in (*rgb, 1.0))
    qw, qz = np.cos(yaw / 2), np.sin(yaw / 2)
    return f"""
    <body name="fish{i}" pos="{pos[0]:.4f} {pos[1]:.4f} {pos[2]:.4f}" quat="{qw:.6f} 0 0 {qz:.6f}" gravcomp="1">
      <freejoint name="fish{i}"/>
      <geom name="fish{i}" type="ellipsoid" size="{a} {b} {c}" rgba="{rgba}" density="1000"
            condim="4" friction="{friction} 0.02 0.001" fluidshape="ellipsoid"
            solref="0.004 1" solimp="0.95 0.99 0.001"/>
      <geom name="fish{i}_tail" type="box" size="{0.25 * a:.4f} 0.002 {0.8 * c:.4f}" pos="{-1.1 * a:.4f} 0 0"
            rgba="{rgba}" contype="0" conaffinity="0" mass="0.0005"/>
    </body>"""


def build_scene_xml(cfg: CellConfig, fish_poses: list[tuple[np.ndarray, float]]) -> str:
    """Complete MJCF string of the cell; fish_poses are (position m, yaw rad) in the world frame."""
    tank, sim, cam = cfg.sim.tank, cfg.sim, cfg.robot.camera
    cx, cy = tank.center_xy
    sx, sy = tank.size_xy
    wall_h = tank.water_depth + tank.wall_height_above_water
    bx, by = tank.bin_center_xy
    bsx, bsy = tank.bin_size_xy
    bin_floor = tank.water_z + 0.02
    geoms = container_geoms("tank", cx, cy, sx, sy, tank.floor_z, wall_h)
    geoms += container_geoms("bin", bx, by, bsx, bsy, bin_floor, 0.08, rgba="0.35 0.55 0.35 1")
    fish = "".join(fish_body_xml(i, p, yaw, sim.fish.friction, sim.fish.colors) for i, (p, yaw) in enumerate(fish_poses))
    return f"""
<mujoco model="dyngrasp_fish_tank">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{sim.timestep_s}" integrator="{sim.integrator}" cone="elliptic"
          impratio="{sim.impratio}" noslip_iterations="{sim.noslip_iterations}"
          density="{tank.fluid_density}" viscosity="{tank.fluid_viscosity}"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="{max(cam.width_px, 640)}" offheight="{max(cam.height_px, 480)}"/>
  </visual>
  <include file="{mjcf_path(cfg.robot.mjcf)}"/>
  <worldbody>
    <light pos="{cx} {cy} 1.5" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"/>
    <geom name="room_floor" type="plane" pos="0 0 {tank.floor_z - 1.0 + 0.0:.3f}" size="3 3 0.1"
          rgba="0.5 0.5 0.5 1"/>
    <geom name="stand" type="box" pos="0 0 {(tank.floor_z - 1.0) / 2 - 0.001:.3f}"
          size="0.09 0.09 {(1.0 - tank.floor_z) / 2:.3f}" rgba="0.3 0.3 0.3 1"/>
    {"".join(geoms)}
    <geom name="water" type="box" pos="{cx} {cy} {tank.floor_z + tank.water_depth / 2}"
          size="{sx / 2} {sy / 2} {tank.water_depth / 2}" rgba="0.2 0.5 0.9 0.25"
          contype="0" conaffinity="0" group="{WATER_GROUP}"/>
    {fish}
  </worldbody>
</mujoco>
"""
