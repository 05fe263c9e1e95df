"""TCP poses of Algorithm 1, base frame: the grasps it may pick, the pre-grasp and its
approach, a levelled grasp, the wrist's yaw goal, the drop, and line 18's trigger test."""

from __future__ import annotations

import numpy as np

from dyngrasp.config import ControllerConfig
from dyngrasp.control.predictors import unwrap_half_turn
from dyngrasp.control.safety import WorkspaceBox
from dyngrasp.geometry import make_T, rotation_angle, tool_yaw, top_down_R, wrap_angle
from dyngrasp.perception.base import PerceptionResult


def usable_grasps(result: PerceptionResult, region: WorkspaceBox, max_tilt_deg: float):
    """Grasps in the base frame that lie in the target region and approach within max_tilt_deg
    of straight down, their feature rows and their objects (base frame; None when perception
    reports none)."""
    g, objects = result.grasps_in_base(), result.objects_in_base()
    if len(g) == 0:
        return g, result.features, objects
    approach_z = g.rotation_matrices[:, 2, 0]
    ok = approach_z <= -np.cos(np.radians(max_tilt_deg))
    ok &= region.inside(g.translations)
    return g[ok], result.features[ok], None if objects is None else objects[ok]


def pregrasp_pose(base_T_tcp_grasp: np.ndarray, distance_m: float) -> np.ndarray:
    """Pre-grasp TCP pose: `distance_m` back along the approach, rotation kept about z only."""
    yaw = tool_yaw(base_T_tcp_grasp[:3, :3])
    p = base_T_tcp_grasp[:3, 3] - base_T_tcp_grasp[:3, 2] * distance_m
    return make_T(top_down_R(yaw), p)


def approach_pose(base_T_tcp_pred: np.ndarray, base_T_tcp_now: np.ndarray,
                  cfg: ControllerConfig) -> np.ndarray:
    """The pre-grasp, raised in a cone over the target by the TCP's horizontal miss beyond
    line 18's reach (`approach_cone`): a wrist camera keeps the target in view until over it."""
    goal = pregrasp_pose(base_T_tcp_pred, cfg.pregrasp_distance_m)
    miss = max(float(np.linalg.norm(goal[:2, 3] - base_T_tcp_now[:2, 3])) - cfg.trigger_xy_distance_m, 0.0)
    goal[2, 3] += min(cfg.approach_cone * miss, cfg.approach_cone_max_m)
    return goal


def drop_pose(base_T_drop: np.ndarray, base_T_tcp_now: np.ndarray) -> np.ndarray:
    """The drop pose at the wrist's yaw modulo a half turn: any yaw drops a fish, and the
    wrist saves the turn."""
    drop = base_T_drop.copy()
    yaw = unwrap_half_turn(tool_yaw(drop[:3, :3]), tool_yaw(base_T_tcp_now[:3, :3]))
    drop[:3, :3] = top_down_R(yaw)
    return drop


def level_grasp(base_T_grasp: np.ndarray) -> np.ndarray:
    """The grasp turned to approach straight down (base -z), its closing axis levelled: same
    grasp point, same yaw (graspnetAPI frame: x approach, y closing, z height)."""
    closing = base_T_grasp[:3, 1].copy()
    closing[2] = 0.0
    norm = float(np.linalg.norm(closing))
    if norm < 1e-6:   # closing straight up or down: no yaw to keep
        return base_T_grasp.copy()
    approach = np.array([0.0, 0.0, -1.0])
    closing /= norm
    level = base_T_grasp.copy()
    level[:3, :3] = np.column_stack([approach, closing, np.cross(approach, closing)])
    return level


def trigger_reached(base_T_tcp_pred: np.ndarray, base_T_tcp_now: np.ndarray,
                    cfg: ControllerConfig) -> bool:
    """Line 18: dt < delta_t, dxy < delta_t_xOy and dR < delta_R between prediction and TCP.

    dR is taken to the pre-grasp orientation of the prediction (top-down at its yaw), which is
    what the TCP servoes to before the trigger: a grasp tilted by more than delta_R would
    otherwise never trigger."""
    d = base_T_tcp_pred[:3, 3] - base_T_tcp_now[:3, 3]
    aim = pregrasp_pose(base_T_tcp_pred, 0.0)[:3, :3]
    return bool(np.linalg.norm(d) < cfg.trigger_distance_m
                and np.linalg.norm(d[:2]) < cfg.trigger_xy_distance_m
                and rotation_angle(aim, base_T_tcp_now[:3, :3]) < np.radians(cfg.trigger_angle_deg))


def wrist_yaw_goal(yaw: float, wrist_yaw: float, neutral_yaw: float, limit_rad: float,
                   max_step_rad: float = np.radians(60)) -> float:
    """The tool yaw to servo to for a grasp at `yaw` (rad, either half turn: the gripper is
    symmetric). The half turn nearer the wrist, unless that turns the wrist more than
    limit_rad from neutral (its joint would run into its stop): then the other one, reached
    through neutral at most max_step_rad per goal so the wrist cannot unwind the wrong way."""
    y = unwrap_half_turn(yaw, wrist_yaw)
    rel = float(wrap_angle(y - neutral_yaw))
    if abs(rel) <= limit_rad:
        return y
    target = rel - np.sign(rel) * np.pi                    # the other half turn, nearer neutral
    now = float(wrap_angle(wrist_yaw - neutral_yaw))
    return neutral_yaw + now + float(np.clip(target - now, -max_step_rad, max_step_rad))
