"""A bin of objects and a floating copy of the arm's gripper and wrist camera, in MuJoCo.

The gripper (pads, housing, camera mount, finger actuators) is read out of the arm's MJCF, so
the hand that picks here is the hand that catches fish. It floats on a weld to a mocap body:
grasp evaluation judges grasps, not arm reach. World frame: z up, bin floor at z = 0.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation, Slerp

from dyngrasp.config import CellConfig
from dyngrasp.data.appearance import Appearance, rgba
from dyngrasp.eval.objects import EvalObject, collision_parts
from dyngrasp.geometry import make_T
from robots import mjcf_path
from sim_fish.camera import WristCamera
from sim_fish.scene import WATER_GROUP, container_geoms

BIN_SIZE_XY = (0.30, 0.24)
BIN_WALL_HEIGHT = 0.08
FAR_AWAY = np.array([5.0, 0.0, -2.0])   # where picked objects go
WATER_LEVEL_M = 0.06                     # with in_water: the bin holds water this deep
SURFACE_WATER_M = 0.075                  # with surface: deep enough to hide the floor
SURFACE_TOP_M = (0.005, 0.025)           # with surface: how far each object's top stands out
# In water, every other object is neutrally buoyant (suspended, like the robot fish) and the
# rest sink slowly to the floor; gravcomp is the fraction of gravity buoyancy cancels.
IN_WATER_GRAVCOMP = (1.0, 0.85)
# How far a placed hand's housing and camera stay from the bin and the table (`hand_clear_of_bin`).
HAND_CLEARANCE_M = 0.005
# The TCP sits 0.14 m along the hand's z axis (rizon4.xml, site `tcp`).
HAND_T_TCP = make_T(t=(0.0, 0.0, 0.14))


def _gripper_parts() -> tuple[str, str, str]:
    """The arm file's <default>, gripper <body> and finger <position> actuators, as XML."""
    root = ET.parse(mjcf_path()).getroot()
    default = root.find("default")
    body = root.find(".//body[@name='gripper']")
    body.set("pos", "0 0 0")
    body.set("childclass", "robot")   # as on the arm: no water drag on the hand
    acts = [a for a in root.find("actuator") if a.tag == "position"]
    return (ET.tostring(default, encoding="unicode"), ET.tostring(body, encoding="unicode"),
            "".join(ET.tostring(a, encoding="unicode") for a in acts))


def _quat(R: np.ndarray) -> np.ndarray:
    """MuJoCo's quaternion order (w, x, y, z) of a rotation matrix."""
    return Rotation.from_matrix(R).as_quat(scalar_first=True)


def _place_free_joint(m: mujoco.MjModel, d: mujoco.MjData, joint: int, world_T_body: np.ndarray) -> None:
    """Free joint `joint`'s position and orientation in d.qpos at a pose."""
    a = m.jnt_qposadr[joint]
    d.qpos[a:a + 3] = world_T_body[:3, 3]
    d.qpos[a + 3:a + 7] = _quat(world_T_body[:3, :3])


def _mesh_xml(name: str, mesh: trimesh.Trimesh) -> str:
    v = " ".join(f"{x:.6f}" for x in np.asarray(mesh.vertices).ravel())
    f = " ".join(str(i) for i in np.asarray(mesh.faces).ravel())
    return f'<mesh name="{name}" vertex="{v}" face="{f}"/>'


def bin_geoms(look: Appearance | None = None) -> list[str]:
    sx, sy = BIN_SIZE_XY
    look = look or Appearance.palette(0)
    return container_geoms("bin", 0.0, 0.0, sx, sy, 0.0, BIN_WALL_HEIGHT, rgba=rgba(look.bin))


def environment_points(spacing_m: float = 0.005) -> np.ndarray:
    """Points on the bin's floor and walls (world), for collision labels and the judge."""
    sx, sy, h, w = *BIN_SIZE_XY, BIN_WALL_HEIGHT, 0.01
    boxes = [((0, 0, -w), (sx / 2 + w, sy / 2 + w, w)),
             ((-sx / 2 - w, 0, h / 2), (w, sy / 2 + 2 * w, h / 2)),
             ((sx / 2 + w, 0, h / 2), (w, sy / 2 + 2 * w, h / 2)),
             ((0, -sy / 2 - w, h / 2), (sx / 2, w, h / 2)),
             ((0, sy / 2 + w, h / 2), (sx / 2, w, h / 2))]
    out = []
    for c, half in boxes:
        box = trimesh.creation.box(2 * np.asarray(half), make_T(t=c))
        pts, _ = trimesh.sample.sample_surface_even(box, int(box.area / spacing_m ** 2 * 1.5),
                                                    radius=spacing_m, seed=0)
        out.append(pts)
    return np.concatenate(out)


def build_bin_xml(cfg: CellConfig, objects: list[EvalObject], drops: list[np.ndarray],
                  in_water: bool = False, look: Appearance | None = None,
                  water_m: float = WATER_LEVEL_M, buoyant: tuple[float, ...] = IN_WATER_GRAVCOMP) -> str:
    """MJCF of the bin, the objects dropped from `drops` (4x4 world poses) and the hand; with
    in_water the bin holds water_m of water (fluid drag, the camera's underwater dropout) and
    object i's buoyancy cancels buoyant[i % len(buoyant)] of its weight. `look` colours
    objects, bin and table (default: the fixed palette)."""
    look = look or Appearance.palette(len(objects))
    if len(look.objects) != len(objects):
        raise ValueError(f"appearance has {len(look.objects)} object colours for {len(objects)} objects")
    default, gripper, actuators = _gripper_parts()
    assets, bodies = [], []
    for i, (obj, pose) in enumerate(zip(objects, drops)):
        geoms = []
        for j, part in enumerate(collision_parts(obj.mesh)):
            assets.append(_mesh_xml(f"obj{i}_p{j}", part))
            geoms.append(f'<geom name="obj{i}_p{j}" type="mesh" mesh="obj{i}_p{j}" density="400" '
                         f'rgba="{rgba(look.objects[i])}" condim="4" friction="1 0.02 0.001"/>')
        q, p = _quat(pose[:3, :3]), pose[:3, 3]
        buoyancy = f' gravcomp="{buoyant[i % len(buoyant)]}"' if in_water else ""
        bodies.append(f'<body name="obj{i}" pos="{p[0]:.4f} {p[1]:.4f} {p[2]:.4f}" '
                      f'quat="{q[0]:.6f} {q[1]:.6f} {q[2]:.6f} {q[3]:.6f}"{buoyancy}>'
                      f'<freejoint name="obj{i}"/>' + "".join(geoms) + "</body>")
    cam = cfg.robot.camera
    tank = cfg.sim.tank
    fluid = f'density="{tank.fluid_density}" viscosity="{tank.fluid_viscosity}"' if in_water else ""
    sx, sy = BIN_SIZE_XY
    light = f"{0.7 * look.light:.3f}"
    water = (f'<geom name="water" type="box" pos="0 0 {water_m / 2}" size="{sx / 2} {sy / 2} '
             f'{water_m / 2}" rgba="0.2 0.5 0.9 0.25" contype="0" conaffinity="0" '
             f'group="{WATER_GROUP}"/>') if in_water else ""
    return f"""
<mujoco model="dyngrasp_bin">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10" {fluid}/>
  <visual><quality shadowsize="0" offsamples="0"/>
    <global offwidth="{max(cam.width_px, 640)}" offheight="{max(cam.height_px, 480)}"/></visual>
  {default}
  <asset>{"".join(assets)}</asset>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true" diffuse="{light} {light} {light}"/>
    <geom name="table" type="plane" pos="0 0 -0.02" size="1 1 0.1" rgba="{rgba(look.table)}"/>
    {"".join(bin_geoms(look))}
    {water}
    <body name="hand_target" mocap="true" pos="0 0 0.6"/>
    <body name="hand" pos="0 0 0.6" gravcomp="1"><freejoint name="hand"/>{gripper}</body>
    {"".join(bodies)}
  </worldbody>
  <equality><weld body1="hand" body2="hand_target" solref="0.01 1"/></equality>
  <actuator>{actuators}</actuator>
</mujoco>
"""


@dataclass
class BinObjectState:
    name: str
    world_T_obj: np.ndarray
    in_bin: bool


class BinWorld:
    """Physics of one bin scene with the floating hand; time advances only in `step`."""

    def __init__(self, cfg: CellConfig, objects: list[EvalObject], rng: np.random.Generator,
                 in_water: bool = False, look: Appearance | None = None, surface: bool = False):
        """surface: the fish tank's case: water deep enough to hide the floor, every object
        neutrally buoyant with its top just above the surface (the camera sees only what
        stands out of the water)."""
        in_water = in_water or surface
        self.cfg, self.objects, self.rng, self.in_water = cfg, objects, rng, in_water
        self.water_m = SURFACE_WATER_M if surface else WATER_LEVEL_M
        drops = []
        sx, sy = BIN_SIZE_XY
        for i in range(len(objects)):
            R = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
            xy = rng.uniform([-sx / 2 + 0.05, -sy / 2 + 0.05], [sx / 2 - 0.05, sy / 2 - 0.05])
            if surface:
                z_rel = np.asarray(objects[i].mesh.vertices) @ R[2]
                z = self.water_m + rng.uniform(*SURFACE_TOP_M) - z_rel.max()
                z = max(z, 0.005 - z_rel.min())   # a tall one stands on the floor, out further
            elif in_water:   # the suspended ones stay where they are put: put them in the water
                z = rng.uniform(0.02, WATER_LEVEL_M - 0.015)
            else:
                z = 0.06 + 0.06 * i
            drops.append(make_T(R, (xy[0], xy[1], z)))
        buoyant = (1.0,) if surface else IN_WATER_GRAVCOMP
        self.model = mujoco.MjModel.from_xml_string(
            build_bin_xml(cfg, objects, drops, in_water, look, self.water_m, buoyant))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._hand_mocap = m.body_mocapid[m.body("hand_target").id]
        self._fingers = [m.actuator("finger_left").id, m.actuator("finger_right").id]
        fr = float(cfg.robot.gripper.force_n)
        for a in self._fingers:
            m.actuator_forcerange[a] = (-fr, fr)
        self._obj_bodies = [m.body(f"obj{i}").id for i in range(len(objects))]
        self._obj_dofs = [int(m.jnt_dofadr[m.joint(f"obj{i}").id]) for i in range(len(objects))]
        hand_bodies = {b for b in range(m.nbody) if m.body_rootid[b] == m.body("hand").id}
        self._hand_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] in hand_bodies}
        self.removed = [False] * len(objects)
        self._finger_joints = [m.actuator_trnid[a, 0] for a in self._fingers]
        self._hand_joint = m.joint("hand").id
        self._probe = mujoco.MjData(m)   # hand placements are tried here, not in the scene
        # The pads may touch the floor (they close along it on a flat object), not enter it.
        pads = {m.body(f"finger_{side}").id for side in ("left", "right")}
        self._clearance = {g: 0.0 if m.geom_bodyid[g] in pads else HAND_CLEARANCE_M
                           for g in sorted(self._hand_geoms)}
        self._fixed_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == 0 and m.geom_contype[g]]
        self.set_fingers(cfg.robot.gripper.max_width_m)
        self.camera = WristCamera(m, self.data, cfg.robot.camera, cfg.robot.camera_noise,
                                  water_z=self.water_m if in_water else -10.0, rng=rng)
        mujoco.mj_forward(m, self.data)
        self.hand_T_cam = np.linalg.inv(self.world_T_hand()) @ self.camera.world_T_cam()

    # --- state -----------------------------------------------------------------------------
    def world_T_hand(self) -> np.ndarray:
        b = self.model.body("hand").id
        return make_T(self.data.xmat[b].reshape(3, 3), self.data.xpos[b])

    def object_pose(self, i: int) -> np.ndarray:
        b = self._obj_bodies[i]
        return make_T(self.data.xmat[b].reshape(3, 3), self.data.xpos[b])

    def in_bin(self) -> list[int]:
        """Objects still in the bin (not picked, not thrown over the wall)."""
        sx, sy = BIN_SIZE_XY
        out = []
        for i in range(len(self.objects)):
            p = self.object_pose(i)[:3, 3]
            if not self.removed[i] and abs(p[0]) < sx / 2 and abs(p[1]) < sy / 2 and -0.02 < p[2] < 0.25:
                out.append(i)
        return out

    def touched_by(self, i: int) -> set[str]:
        """Names of the hand's geoms touching object i."""
        geoms = set(np.flatnonzero(self.model.geom_bodyid == self._obj_bodies[i]))
        touched = set()
        for c in self.data.contact[: self.data.ncon]:
            for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if a in self._hand_geoms and b in geoms:
                    touched.add(self.model.geom(a).name)
        return touched

    def pad_contacts(self, i: int) -> bool:
        """Whether both pads touch object i."""
        return {"pad_left", "pad_right"} <= self.touched_by(i)

    # --- actions ---------------------------------------------------------------------------
    def set_fingers(self, width_m: float) -> None:
        self.data.ctrl[self._fingers] = np.clip(width_m / 2, 0.0, 0.0425)

    def set_hand_target(self, world_T_tcp: np.ndarray) -> None:
        T = world_T_tcp @ np.linalg.inv(HAND_T_TCP)
        self.data.mocap_pos[self._hand_mocap] = T[:3, 3]
        self.data.mocap_quat[self._hand_mocap] = _quat(T[:3, :3])

    def _set_free_body(self, joint: str, world_T_body: np.ndarray) -> None:
        """A free body at a pose, at rest."""
        j = self.model.joint(joint).id
        _place_free_joint(self.model, self.data, j, world_T_body)
        v = self.model.jnt_dofadr[j]
        self.data.qvel[v:v + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def teleport_hand(self, world_T_tcp: np.ndarray) -> None:
        """Put hand and target at a pose at once (between attempts, nothing in hand)."""
        self.set_hand_target(world_T_tcp)
        self._set_free_body("hand", world_T_tcp @ np.linalg.inv(HAND_T_TCP))

    def step(self, seconds: float) -> None:
        for _ in range(max(1, int(round(seconds / self.model.opt.timestep)))):
            mujoco.mj_step(self.model, self.data)

    def settle(self, max_s: float = 5.0, speed_m_s: float = 0.005,
               turn_rad_s: float = 0.05) -> float:
        """Step until every object left in the bin is at rest (or max_s has passed): a box
        teetering against a wall still turns at 0.3 rad/s after 1.5 s. Returns the time taken."""
        t = 0.0
        while t < max_s:
            self.step(0.1)
            t += 0.1
            # A free joint's velocity: linear (world), then angular (body frame).
            v = np.array([self.data.qvel[self._obj_dofs[i]:self._obj_dofs[i] + 6]
                          for i in self.in_bin()]).reshape(-1, 6)
            if not len(v) or (np.linalg.norm(v[:, :3], axis=1).max() < speed_m_s and
                              np.linalg.norm(v[:, 3:], axis=1).max() < turn_rad_s):
                break
        return t

    def move_tcp(self, start: np.ndarray, goal: np.ndarray, seconds: float) -> None:
        """Drive the hand target along a straight line (slerped rotation) from start to goal,
        starting and stopping smoothly (a quintic in time: zero speed and acceleration at both
        ends), as an arm's trajectory does; a hand that stopped dead within a step shook
        held objects out of the pads."""
        n = max(2, int(seconds / 0.01))
        slerp = Slerp([0, 1], Rotation.from_matrix([start[:3, :3], goal[:3, :3]]))
        t = np.linspace(0, 1, n)
        for s in t ** 3 * (10 - 15 * t + 6 * t ** 2):
            T = make_T(slerp([s]).as_matrix()[0], (1 - s) * start[:3, 3] + s * goal[:3, 3])
            self.set_hand_target(T)
            self.step(0.01)

    def place(self, i: int, world_T_obj: np.ndarray) -> None:
        """Put object i at a pose, at rest."""
        self._set_free_body(f"obj{i}", world_T_obj)

    def wall_gap_m(self, i: int) -> float:
        """How far object i's mesh stays from the nearest wall, inside the bin (negative: over
        or outside a wall)."""
        sx, sy = BIN_SIZE_XY
        T = self.object_pose(i)
        v = np.asarray(self.objects[i].mesh.vertices) @ T[:3, :3].T + T[:3, 3]
        return float(min(sx / 2 - np.abs(v[:, 0]).max(), sy / 2 - np.abs(v[:, 1]).max()))

    def put_back(self, indices: list[int], wall_gap_m: float = 0.03) -> None:
        """The operator's hand: lay objects down again, each at a seeded random orientation a
        few centimetres up (in water: in the water, as at the drop), where all of it is at
        least wall_gap_m inside the walls, and let them settle."""
        half = np.asarray(BIN_SIZE_XY) / 2
        for k, i in enumerate(indices):
            R = Rotation.random(random_state=int(self.rng.integers(2**31))).as_matrix()
            reach = float(np.linalg.norm(self.objects[i].mesh.vertices, axis=1).max())
            room = np.maximum(half - wall_gap_m - reach, 0.0)
            xy = self.rng.uniform(-room, room)
            z = self.rng.uniform(0.02, self.water_m - 0.015) if self.in_water \
                else 0.03 + reach + 0.05 * k
            self.place(i, make_T(R, (xy[0], xy[1], z)))
        self.step(1.0)
        self.settle()

    def close_and_lift(self, world_T_tcp: np.ndarray, closing_s: float, lift_m: float) -> None:
        """With the TCP at world_T_tcp: close the fingers from their opening over closing_s,
        let the grip settle, lift straight up by lift_m and hold."""
        opened = self.finger_opening()
        for s in np.linspace(1, 0, max(2, int(closing_s / 0.01))):
            self.set_fingers(s * opened)
            self.step(0.01)
        self.step(0.3)
        lifted = world_T_tcp.copy()
        lifted[2, 3] += lift_m
        self.move_tcp(world_T_tcp, lifted, 0.8)
        self.step(0.4)

    def hand_clear_of_bin(self, world_T_tcp: np.ndarray, opening_m: float) -> bool:
        """Whether the whole hand, with the TCP at world_T_tcp and the pads at opening_m,
        stays out of the bin's floor and walls and the table: the housing and camera
        HAND_CLEARANCE_M clear, the pads not inside. MuJoCo's signed distances, on a probe
        copy of the scene's state."""
        m, d = self.model, self._probe
        d.qpos[:] = self.data.qpos
        _place_free_joint(m, d, self._hand_joint, world_T_tcp @ np.linalg.inv(HAND_T_TCP))
        for j in self._finger_joints:
            d.qpos[m.jnt_qposadr[j]] = np.clip(opening_m / 2, *m.jnt_range[j])
        mujoco.mj_kinematics(m, d)
        return all(mujoco.mj_geomDistance(m, d, h, f, HAND_CLEARANCE_M, None) >= clear
                   for h, clear in self._clearance.items() for f in self._fixed_geoms)

    def finger_opening(self) -> float:
        """The commanded opening between the pads (m)."""
        return 2.0 * float(self.data.ctrl[self._fingers[0]])

    def remove(self, i: int) -> None:
        """Take a picked object out of the scene: far away, weightless, touching nothing."""
        self.removed[i] = True
        m = self.model
        geoms = np.flatnonzero(m.geom_bodyid == self._obj_bodies[i])
        m.geom_contype[geoms] = 0
        m.geom_conaffinity[geoms] = 0
        m.body_gravcomp[self._obj_bodies[i]] = 1.0
        self._set_free_body(f"obj{i}", make_T(self.object_pose(i)[:3, :3], FAR_AWAY + (0.3 * i, 0, 0)))

    def close(self) -> None:
        self.camera.close()
