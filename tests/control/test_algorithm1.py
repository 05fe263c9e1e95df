"""Algorithm 1 state machine on synthetic perception results (no simulator)."""

import numpy as np
import pytest

from dyngrasp.config import ControllerConfig, GripperConfig, WorkspaceConfig
from dyngrasp.control.algorithm1 import DynamicGraspController, State
from dyngrasp.control.grasp_poses import level_grasp, pregrasp_pose, trigger_reached
from dyngrasp.control.predictors import MomentumPredictor
from dyngrasp.control.safety import WorkspaceBox
from dyngrasp.control.trackers import NearestTracker
from dyngrasp.geometry import make_T, rot_x, rot_z, rotation_angle, tool_yaw, top_down_R
from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.base import PerceptionResult
from robots.gripper import base_T_tcp_from_grasp

DEPTH = 0.02


def top_down_grasp(p, yaw: float = 0.0) -> np.ndarray:
    """Grasp frame (x approach down, y closing at `yaw`) at p, base frame."""
    approach = np.array([0.0, 0.0, -1.0])
    side = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    return make_T(np.column_stack([approach, side, np.cross(approach, side)]), p)


def result(points, stamp_s: float, scores=None, yaw: float = 0.0) -> PerceptionResult:
    """Grasps given directly in the base frame (camera at the base origin)."""
    points = np.atleast_2d(points)
    poses = np.array([top_down_grasp(p, yaw) for p in points])
    scores = np.full(len(points), 0.5) if scores is None else scores
    g = GraspGroup.from_poses(poses, scores, 0.04, DEPTH) if len(points) else GraspGroup()
    return PerceptionResult(g, np.zeros((len(g), 3)), int(stamp_s * 1e9), np.eye(4))


def empty(stamp_s: float) -> PerceptionResult:
    return PerceptionResult(GraspGroup(), np.zeros((0, 3)), int(stamp_s * 1e9), np.eye(4))


PAPER = ControllerConfig(perception="oracle", strategy="paper", descend_time_s=0.1, approach_cone=0.0,
                         object_centre=False, trigger_min_updates=0,
                         trigger_max_innovation_m=None, track_from_ready_m=None,
                         refine_while_grasping=True, grasp_top_down=False, grasp_extra_depth_m=0.0)
# The test grasps (yaw 0) put the TCP at tool yaw pi: the ready pose faces the same way.
READY_TCP = make_T(top_down_R(np.pi), [0.4, 0.0, 0.2])
FAR_TCP = make_T(top_down_R(np.pi), [0.4, 0.3, 0.2])

@pytest.fixture
def ctrl():
    events = []
    region = WorkspaceBox(WorkspaceConfig(min_xyz=(0.2, -0.3, -0.4), max_xyz=(0.7, 0.3, -0.1)))
    # The paper's Algorithm 1 alone: no cone, no object centring (tested on their own below).
    c = DynamicGraspController(PAPER, GripperConfig(), NearestTracker(0.06),
                               MomentumPredictor(10), region, READY_TCP,
                               make_T(top_down_R(0.0), [0.0, -0.5, 0.1]), -0.15,
                               on_event=events.append)
    c.events = events
    return c


def kinds(ctrl):
    return [e.kind for e in ctrl.events]


def test_pregrasp_is_back_along_approach_and_keeps_only_yaw():
    tilted = make_T(rot_z(0.7) @ rot_x(np.pi + 0.3), [0.5, 0.1, -0.2])
    pre = pregrasp_pose(tilted, 0.035)
    assert np.allclose(pre[:3, 3], tilted[:3, 3] - 0.035 * tilted[:3, 2])
    assert np.allclose(pre[:3, 2], [0.0, 0.0, -1.0])          # rotation about z only
    assert tool_yaw(pre[:3, :3]) == pytest.approx(tool_yaw(tilted[:3, :3]))


def test_a_levelled_grasp_approaches_straight_down_at_the_same_yaw_and_point():
    p = [0.5, 0.1, -0.2]
    tilted = top_down_grasp(p, yaw=0.4)
    tilted[:3, :3] = rot_z(0.4) @ rot_x(0.3) @ rot_z(-0.4) @ tilted[:3, :3]   # tipped 0.3 rad
    assert tilted[2, 0] > -0.99
    level = level_grasp(tilted)
    np.testing.assert_allclose(level[:3, 0], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(level[:3, :3] @ level[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(level[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_allclose(level[:3, 3], p)
    closing = tilted[:3, 1][:2] / np.linalg.norm(tilted[:3, 1][:2])
    np.testing.assert_allclose(level[:2, 1], closing, atol=1e-12)
    np.testing.assert_allclose(level_grasp(top_down_grasp(p, 0.4)), top_down_grasp(p, 0.4), atol=1e-12)


def test_trigger_thresholds_are_the_papers():
    cfg = ControllerConfig()
    base = make_T(top_down_R(0.0), [0.5, 0.0, -0.2])

    def moved(dp, yaw=0.0):
        return make_T(top_down_R(yaw), base[:3, 3] + dp)

    assert trigger_reached(moved([0.0, 0.0, 0.054]), base, cfg)            # dt < 5.5 cm
    assert not trigger_reached(moved([0.0, 0.0, 0.056]), base, cfg)
    assert trigger_reached(moved([0.019, 0.0, 0.0]), base, cfg)             # dxy < 2 cm
    assert not trigger_reached(moved([0.015, 0.015, 0.0]), base, cfg)
    assert trigger_reached(moved([0, 0, 0], np.radians(19)), base, cfg)     # dR < 20 deg
    assert not trigger_reached(moved([0, 0, 0], np.radians(21)), base, cfg)


def test_first_frame_picks_best_grasp_inside_region_and_tracks(ctrl):
    pts = [[0.4, 0.0, -0.2], [0.5, 0.1, -0.2], [0.9, 0.0, -0.2]]   # the last is outside
    ctrl.on_perception(result(pts, 0.0, scores=np.array([0.3, 0.6, 0.99])), 0.1, FAR_TCP)
    assert ctrl.state is State.TRACKING
    assert np.allclose(ctrl.target[:3, 3], pts[1])
    assert kinds(ctrl) == ["track_started"]
    # The goal is the pre-grasp, 3.5 cm above the TCP of the grasp.
    tcp = base_T_tcp_from_grasp(top_down_grasp(pts[1]), DEPTH)
    assert np.allclose(ctrl.goal.base_T_tcp[:3, 3], tcp[:3, 3] + [0, 0, 0.035], atol=1e-9)


def test_grasps_outside_region_or_too_tilted_are_ignored(ctrl):
    ctrl.on_perception(result([[0.9, 0.0, -0.2]], 0.0), 0.1, FAR_TCP)
    assert ctrl.state is State.READY
    side_grasp = make_T(rot_z(0.0), [0.5, 0.0, -0.2])   # approach along +x
    g = GraspGroup.from_poses(side_grasp[None], 0.9, 0.04, DEPTH)
    ctrl.on_perception(PerceptionResult(g, np.zeros((1, 3)), 0, np.eye(4)), 0.1, FAR_TCP)
    assert ctrl.state is State.READY and ctrl.target is None


def test_lost_target_goes_ready_and_reinitialises(ctrl):
    ctrl.on_perception(result([[0.4, 0.0, -0.2]], 0.0), 0.1, FAR_TCP)
    ctrl.on_perception(result([[0.41, 0.0, -0.2]], 0.1), 0.2, FAR_TCP)
    assert len(ctrl.predictor.buffer) == 2
    # A frame without grasps inside the grace period: the prediction coasts on.
    ctrl.on_perception(empty(0.2), 0.3, FAR_TCP)
    assert ctrl.state is State.TRACKING
    assert ctrl.goal.base_T_tcp[0, 3] > 0.41                       # still moving with the fish
    ctrl.on_perception(empty(0.5), 0.6, FAR_TCP)                   # line 7-9: unseen 0.4 s
    assert ctrl.state is State.READY and ctrl.target is None
    assert len(ctrl.predictor.buffer) == 0
    assert np.allclose(ctrl.goal.base_T_tcp, READY_TCP)
    # Re-initialisation: the next frame starts a new track on the best grasp.
    ctrl.on_perception(result([[0.3, 0.1, -0.2], [0.5, -0.1, -0.2]], 0.6,
                              scores=np.array([0.2, 0.8])), 0.7, FAR_TCP)
    assert ctrl.state is State.TRACKING
    assert np.allclose(ctrl.target[:3, 3], [0.5, -0.1, -0.2])
    # Only grasps beyond the tracker's reach, for longer than the grace: association lost.
    for k in range(4):
        ctrl.on_perception(result([[0.3, 0.1, -0.2]], 0.7 + 0.1 * k), 0.8 + 0.1 * k, FAR_TCP)
    assert ctrl.state is State.READY
    assert [e.data.get("reason") for e in ctrl.events if e.kind == "lost"] == \
        ["no grasps", "association lost"]


def test_paper_mode_loses_target_on_the_first_empty_frame(ctrl):
    ctrl.cfg = PAPER.model_copy(update={"lost_after_s": 0.0})
    ctrl.on_perception(result([[0.4, 0.0, -0.2]], 0.0), 0.1, FAR_TCP)
    ctrl.on_perception(empty(0.033), 0.133, FAR_TCP)
    assert ctrl.state is State.READY


def test_tracker_compares_with_the_predicted_position_after_a_gap(ctrl):
    v = np.array([0.2, 0.0, 0.0])
    for k in range(4):
        t = k * 0.1
        ctrl.on_perception(result([np.array([0.3, 0.0, -0.2]) + v * t], t), t + 0.1, FAR_TCP)
    ctrl.on_perception(empty(0.4), 0.5, FAR_TCP)
    # 0.2 s after the last sighting the fish is 4 cm on (and another grasp sits 3.5 cm behind
    # the last sighting): the track continues on the fish, not on the stale neighbour.
    ctrl.on_perception(result([[0.325, 0.0, -0.2], [0.40, 0.0, -0.2]], 0.5), 0.6, FAR_TCP)
    assert ctrl.state is State.TRACKING
    assert np.allclose(ctrl.target[:3, 3], [0.40, 0.0, -0.2])


def test_tracking_predicts_ahead_by_momentum(ctrl):
    v = np.array([0.1, 0.0, 0.0])
    for k in range(10):
        t = k / 30
        ctrl.on_perception(result([np.array([0.4, 0.0, -0.2]) + v * t], t), t + 0.1, FAR_TCP)
    assert ctrl.state is State.TRACKING
    last = 9 / 30
    horizon = 0.1 + ctrl.horizon_s                       # latency + closing + descend
    expect = np.array([0.4, 0.0, -0.2]) + v * (last + horizon)
    assert ctrl.prediction.position == pytest.approx(expect, abs=1e-9)
    assert ctrl.goal.twist[:3] == pytest.approx(v)


def run_grasp_cycle(ctrl, width_after_close: float):
    """Trigger a grasp by putting the TCP on the grasp, then tick the timed transitions."""
    g = [0.5, 0.0, -0.2]
    on_grasp = base_T_tcp_from_grasp(top_down_grasp(g), DEPTH)
    ctrl.on_perception(result([g], 0.0), 0.0, on_grasp)
    assert ctrl.state is State.GRASPING
    assert kinds(ctrl) == ["track_started", "attempt_started"]
    assert np.allclose(ctrl.goal.base_T_tcp, on_grasp)   # still fish: the grasp itself
    actions, t = [], 0.0
    while t < 1.0 and ctrl.state is State.GRASPING:
        ctrl.step(t, on_grasp, 0.085)
        actions.append(ctrl.gripper_action)
        t += 0.002
    assert actions.count("close") == 1
    assert ctrl.state is State.LIFTING
    ctrl.step(t, on_grasp, width_after_close)
    return t


def test_full_cycle_grasp_lift_transport_release(ctrl):
    t = run_grasp_cycle(ctrl, width_after_close=0.03)
    assert ctrl.state is State.LIFTING
    assert ctrl.goal.base_T_tcp[2, 3] == pytest.approx(-0.15 + 0.15)
    ctrl.step(t, ctrl.goal.base_T_tcp, 0.03)
    assert ctrl.state is State.TRANSPORT
    ctrl.step(t + 0.1, ctrl.base_T_drop, 0.03)
    assert ctrl.gripper_action == "open"
    ctrl.step(t + 0.6, ctrl.base_T_drop, 0.085)
    assert ctrl.state is State.READY
    assert kinds(ctrl)[-2:] == ["gripper_closed", "released"]
    assert np.allclose(ctrl.goal.base_T_tcp, READY_TCP)


def test_empty_gripper_after_close_is_a_miss(ctrl):
    run_grasp_cycle(ctrl, width_after_close=0.001)
    assert ctrl.state is State.READY
    assert ctrl.gripper_action == "open"
    assert kinds(ctrl)[-2:] == ["gripper_closed", "missed"]
    assert ctrl.target is None


def test_perception_is_ignored_while_carrying(ctrl):
    run_grasp_cycle(ctrl, width_after_close=0.03)
    ctrl.on_perception(result([[0.4, 0.0, -0.2]], 2.0), 2.0, FAR_TCP)
    assert ctrl.state is State.LIFTING


def test_yaw_is_tracked_modulo_half_turn(ctrl):
    # A symmetric gripper: a grasp that flips by ~pi is the same grasp, not a spin.
    for k, yaw in enumerate([3.10, -3.12, 3.11, -3.10]):
        t = k / 30
        ctrl.on_perception(result([[0.4, 0.0, -0.2]], t, yaw=yaw), t + 0.1, FAR_TCP)
    assert abs(ctrl.prediction.yaw_rate) < 1.0
    pred_R = ctrl.goal.base_T_tcp[:3, :3]
    assert rotation_angle(pred_R, top_down_R(tool_yaw(pred_R))) < 1e-9


def test_fingers_close_only_near_the_grasp(ctrl):
    g = [0.5, 0.0, -0.2]
    on_grasp = base_T_tcp_from_grasp(top_down_grasp(g), DEPTH)
    above = on_grasp.copy()
    above[2, 3] += 0.03
    ctrl.on_perception(result([g], 0.0), 0.0, above)      # 3 cm above: inside the trigger
    assert ctrl.state is State.GRASPING
    ctrl.step(0.1, above, 0.085)
    assert ctrl.gripper_action is None                      # still descending
    ctrl.step(0.15, on_grasp, 0.085)
    assert ctrl.gripper_action == "close"


def make_ctrl(cfg: ControllerConfig) -> DynamicGraspController:
    region = WorkspaceBox(WorkspaceConfig(min_xyz=(0.2, -0.3, -0.4), max_xyz=(0.7, 0.3, -0.1)))
    c = DynamicGraspController(cfg, GripperConfig(), NearestTracker(0.06), MomentumPredictor(10),
                               region, READY_TCP, make_T(top_down_R(0.0), [0.0, -0.5, 0.1]), -0.15)
    return c


def test_the_cone_keeps_the_tcp_high_until_it_is_over_the_target():
    cfg = PAPER.model_copy(update={"approach_cone": ControllerConfig().approach_cone})
    c = make_ctrl(cfg)
    g = [0.5, 0.0, -0.2]
    pre = pregrasp_pose(base_T_tcp_from_grasp(top_down_grasp(g), DEPTH), cfg.pregrasp_distance_m)
    c.on_perception(result([g], 0.0), 0.0, FAR_TCP)               # 0.32 m off in xy
    assert c.goal.base_T_tcp[2, 3] == pytest.approx(pre[2, 3] + cfg.approach_cone_max_m)
    over = make_T(top_down_R(np.pi), [0.5, 0.05, 0.1])            # 5 cm off: raised 1.5 x 3 cm
    c.on_perception(result([g], 0.1), 0.1, over)
    assert c.goal.base_T_tcp[2, 3] == pytest.approx(pre[2, 3] + cfg.approach_cone * 0.03, abs=1e-6)
    above = make_T(top_down_R(np.pi), [0.5, 0.01, 0.1])           # within delta_t_xOy: plain
    c.on_perception(result([g], 0.2), 0.2, above)
    assert c.goal.base_T_tcp[2, 3] == pytest.approx(pre[2, 3], abs=1e-6)


def test_the_trigger_is_checked_between_frames_when_the_tcp_arrives():
    c = make_ctrl(PAPER)
    g = [0.5, 0.0, -0.2]
    c.on_perception(result([g], 0.0), 0.0, FAR_TCP)
    assert c.state is State.TRACKING
    c.step(0.05, FAR_TCP, 0.085)
    assert c.state is State.TRACKING
    at_pregrasp = c.goal.base_T_tcp.copy()
    c.step(0.08, at_pregrasp, 0.085)                               # no new frame needed
    assert c.state is State.GRASPING


def test_the_wrist_turns_to_the_reachable_half_turn_through_neutral():
    from dyngrasp.control.grasp_poses import wrist_yaw_goal

    lim = np.radians(100)
    # Within the limit: the half turn nearer the wrist.
    assert wrist_yaw_goal(0.5 + np.pi, 0.4, 0.0, lim) == pytest.approx(0.5)
    # The nearer half turn is 110 deg from neutral: go for the other one (-70 deg), through
    # neutral, at most 60 deg per goal.
    got = wrist_yaw_goal(np.radians(110), np.radians(95), 0.0, lim)
    assert got == pytest.approx(np.radians(35))
    assert wrist_yaw_goal(np.radians(110), np.radians(-50), 0.0, lim) == pytest.approx(np.radians(-70))


def test_object_centring_measures_the_body_not_the_grasp_picked():
    """Grasps along a 10 cm body moving +x at 0.1 m/s; each frame returns a different subset,
    the nearest one to the last target sits where the body was. The centre moves with it."""
    cfg = ControllerConfig(approach_cone=0.0, track_from_ready_m=None)
    c = make_ctrl(cfg)
    rng = np.random.default_rng(0)
    for k in range(8):
        t = 0.1 * k
        body = np.column_stack([0.4 + 0.1 * t + np.linspace(-0.05, 0.05, 11), np.zeros(11),
                                np.full(11, -0.2)])
        keep = np.sort(rng.choice(11, 9, replace=False))
        c.on_perception(result(body[keep], t), t, FAR_TCP)
    pred = c.predictor.predict(0.7)
    assert pred.position[0] == pytest.approx(0.4 + 0.07, abs=0.02)
    assert pred.velocity[0] == pytest.approx(0.1, abs=0.05)


def track_moving(c, v, frames=6, p0=(0.4, 0.0, -0.2), tcp=FAR_TCP):
    """Frames at 30 Hz of one grasp moving at v (m/s); returns the last frame's time."""
    for k in range(frames):
        t = k / 30
        c.on_perception(result([np.array(p0) + v * t], t), t, tcp)
    return t


def test_the_goal_follows_the_prediction_between_frames():
    c = make_ctrl(PAPER)
    v = np.array([0.1, 0.0, 0.0])
    t = track_moving(c, v)
    before = c.goal.base_T_tcp[:3, 3].copy()
    c.step(t + 0.02, FAR_TCP, 0.085)                               # no new frame
    assert c.goal.base_T_tcp[:3, 3] - before == pytest.approx(v * 0.02, abs=1e-9)


def test_the_grasp_goal_is_where_the_fish_will_be_when_the_fingers_have_closed():
    c = make_ctrl(PAPER)
    v = np.array([0.1, 0.0, 0.0])
    t = track_moving(c, v, frames=4)
    assert c.horizon_s == pytest.approx(0.4)
    c.step(t + 0.02, c.base_T_tcp_pred, 0.085)                    # the TCP is there: line 18
    assert c.state is State.GRASPING
    entry = c._state_since
    for dt in (0.05, 0.2):                                         # no frames meanwhile
        now = t + 0.02 + dt
        c.step(now, c.goal.base_T_tcp, 0.085)
        at = entry + 0.3 + 0.05   # the paper's: where the fingers will have closed, from the entry
        expect = np.array([0.4, 0.0, -0.2]) + v * at
        tcp = c.goal.base_T_tcp[:3, 3]
        assert tcp[:2] == pytest.approx(expect[:2], abs=1e-9)
        assert c.goal.twist[:3] == pytest.approx(v)


def test_camera_grasp_goals_go_deeper_than_the_detected_depth_and_the_oracles_do_not():
    from dyngrasp.config import CellConfig
    from dyngrasp.presets import with_overrides

    oracle_extra = with_overrides(CellConfig(), perception="oracle").controller.grasp_extra_depth_m
    z = {}
    for perception, extra in (("analytic", 0.0), ("analytic", 0.015), ("oracle", oracle_extra)):
        cfg = PAPER.model_copy(update={"perception": perception, "grasp_extra_depth_m": extra})
        c = make_ctrl(cfg)
        t = track_moving(c, np.zeros(3), frames=4)
        pregrasp_z = c.goal.base_T_tcp[2, 3]
        c.step(t + 0.02, c.base_T_tcp_pred, 0.085)                # line 18
        assert c.state is State.GRASPING
        z[perception, extra] = pregrasp_z, c.goal.base_T_tcp[2, 3]
    assert z["analytic", 0.015][1] == pytest.approx(z["analytic", 0.0][1] - 0.015, abs=1e-9)
    assert z["analytic", 0.015][0] == pytest.approx(z["analytic", 0.0][0], abs=1e-9)  # pre-grasp
    assert z["oracle", oracle_extra] == pytest.approx(z["analytic", 0.0], abs=1e-9)


def test_line_18_waits_for_a_settled_track():
    """The TCP already where line 18 wants it: the trigger still waits for
    trigger_min_updates measurements, and after a measurement far from its prediction (a turn,
    a jump) until they agree again."""
    cfg = PAPER.model_copy(update={"trigger_min_updates": 4, "trigger_max_innovation_m": 0.015})
    g = np.array([0.5, 0.0, -0.2])
    tcp_at = base_T_tcp_from_grasp(top_down_grasp(g), DEPTH)
    c = make_ctrl(cfg)
    states = []
    for k in range(5):
        c.on_perception(result([g], 0.1 * k), 0.1 * k, tcp_at)
        states.append(c.state)
    assert states == [State.TRACKING] * 3 + [State.GRASPING] * 2
    c = make_ctrl(cfg)
    for k in range(5):
        c.on_perception(result([g], 0.1 * k), 0.1 * k, FAR_TCP)
    assert c.track.settled()
    jumped = g + [0.0, 0.05, 0.0]                                   # within nearest's reach
    c.on_perception(result([jumped], 0.5), 0.5, base_T_tcp_from_grasp(top_down_grasp(jumped), DEPTH))
    assert not c.track.settled() and c.state is State.TRACKING


def test_the_cloud_segment_measures_the_object():
    """With objects from perception (object_source: cloud) the predictor is fed the segment's
    centre at the grasp's height and its long axis, whatever grasp was picked on it."""
    cfg = PAPER.model_copy(update={"object_centre": True})
    c = make_ctrl(cfg)
    grasps = np.array([[0.45, 0.02, -0.2], [0.47, 0.02, -0.2]])   # both near the tail
    r = result(grasps, 0.0)
    axis = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    objects = np.tile(np.r_[0.5, 0.0, -0.19, axis], (2, 1))
    c.on_perception(PerceptionResult(r.grasps, r.features, r.stamp_ns, r.base_T_cam,
                                     objects=objects), 0.0, FAR_TCP)
    pred = c.predictor.predict(0.0)
    assert pred.position == pytest.approx([0.5, 0.0, -0.2])
    assert np.cos(2 * (pred.yaw - 0.3)) == pytest.approx(1.0)      # modulo a half turn


def test_a_segment_of_touching_objects_falls_back_to_the_grasps():
    """A segment centre farther than object_radius_m from the grasp (two fish touching): the
    grasps connected to the tracked one measure its object instead."""
    cfg = PAPER.model_copy(update={"object_centre": True})
    c = make_ctrl(cfg)
    grasps = np.array([[0.45, 0.0, -0.2], [0.47, 0.0, -0.2]])
    r = result(grasps, 0.0)
    objects = np.tile([0.55, 0.05, -0.19, 1.0, 0.0, 0.0], (2, 1))   # 11 cm away
    c.on_perception(PerceptionResult(r.grasps, r.features, r.stamp_ns, r.base_T_cam,
                                     objects=objects), 0.0, FAR_TCP)
    assert c.predictor.predict(0.0).position == pytest.approx([0.46, 0.0, -0.2])


def test_a_segment_cut_by_the_edge_of_view_is_centred_from_its_seen_end():
    """Close over a long object the wrist camera sees only its far end: the centroid slides
    there. The controller centres it half the length (from the uncut views) back from the end
    it sees instead."""
    cfg = PAPER.model_copy(update={"object_centre": True})
    c = make_ctrl(cfg)
    fed = []
    c.observers.append(lambda kind, d: kind == "measured" and fed.append(np.array(d["position"])))
    axis = np.array([1.0, 0.0, 0.0])
    grasps = np.array([[0.5, 0.0, -0.2]])
    whole = np.r_[0.5, 0.0, -0.19, axis, -0.05, 0.05, 0.0, 0.0]          # 10 cm, both ends seen
    far_half = np.r_[0.53, 0.0, -0.19, axis, -0.02, 0.02, 1.0, 0.0]      # the back end cut
    for k, obj in enumerate([whole, whole, far_half]):
        r = result(grasps, 0.1 * k)
        c.on_perception(PerceptionResult(r.grasps, r.features, r.stamp_ns, r.base_T_cam,
                                         objects=obj[None]), 0.1 * k, FAR_TCP)
    assert fed[-1] == pytest.approx([0.5, 0.0, -0.2])
    c.configure(cfg.model_copy(update={"object_seen_end": False}))
    r = result(grasps, 0.3)
    c.on_perception(PerceptionResult(r.grasps, r.features, r.stamp_ns, r.base_T_cam,
                                     objects=far_half[None]), 0.3, FAR_TCP)
    assert fed[-1] == pytest.approx([0.53, 0.0, -0.2])


def test_the_tracked_objects_speed_comes_from_the_ends_seen_in_two_frames():
    """The predictor is given the object's speed when two segments of the track, close in
    time, show a tip each: here the body moves 1 cm along x per 0.1 s while the centroid
    stays put (its front end leaves the view). Not across a gap, nor into a new track."""
    cfg = PAPER.model_copy(update={"object_centre": True})
    c = make_ctrl(cfg)
    speeds = []
    c.observers.append(lambda kind, d: kind == "measured" and speeds.append(d["speed"]))
    axis = np.array([1.0, 0.0, 0.0])
    grasps = np.array([[0.5, 0.0, -0.2]])

    def frame(stamp_s, centre_x, lo, hi, front_cut):
        r = result(grasps, stamp_s)
        obj = np.r_[centre_x, 0.0, -0.19, axis, lo, hi, 0.0, front_cut]
        c.on_perception(PerceptionResult(r.grasps, r.features, r.stamp_ns, r.base_T_cam,
                                         objects=obj[None]), stamp_s, FAR_TCP)

    frame(0.0, 0.50, -0.05, 0.05, 0.0)
    frame(0.1, 0.50, -0.04, 0.04, 1.0)          # back tip 1 cm on, front cut
    frame(0.5, 0.50, -0.03, 0.03, 1.0)          # 0.4 s later: too long for one object's motion
    assert speeds[0] is None and speeds[2] is None
    speed, unit = speeds[1]
    assert speed * unit == pytest.approx([0.1, 0.0])
    c.abort(0.6, "test")
    frame(0.6, 0.50, -0.05, 0.05, 0.0)          # a new track starts without a speed
    assert speeds[-1] is None


def test_a_new_track_waits_for_a_frame_from_the_ready_pose():
    """After an attempt the TCP is low, its camera sees its own fingers: no track starts from
    there, nor from a frame captured before the TCP got back to the ready pose. A fresh
    controller, or one whose track was lost while hovering, looks at once."""
    c = make_ctrl(PAPER.model_copy(update={"track_from_ready_m": 0.03}))
    g = [0.5, 0.0, -0.2]
    low = base_T_tcp_from_grasp(top_down_grasp(np.array(g)), DEPTH)
    c.on_perception(result([g], 0.0), 0.0, low)
    assert c.state is State.GRASPING                # line 18 at once: the TCP is there
    c.abort(0.05, "missed")
    c.step(0.1, low, 0.085)
    c.on_perception(result([g], 0.1), 0.15, low)
    assert c.state is State.READY
    c.step(0.5, READY_TCP, 0.085)                   # back at the ready pose at 0.5 s
    c.on_perception(result([g], 0.4), 0.6, READY_TCP)
    assert c.state is State.READY                   # captured at 0.4 s, still on the way up
    c.on_perception(result([g], 0.5), 0.7, FAR_TCP)
    assert c.state is State.TRACKING
    c.on_perception(empty(1.5), 1.5, FAR_TCP)       # lost while hovering: no trip back up
    assert c.state is State.READY
    c.on_perception(result([g], 1.6), 1.6, FAR_TCP)
    assert c.state is State.TRACKING


def test_step_returns_one_typed_output_and_observers_see_each_measurement():
    c = make_ctrl(PAPER)
    seen = []
    c.observers.append(lambda kind, data: seen.append((kind, data)))
    v = np.array([0.1, 0.0, 0.0])
    t = track_moving(c, v, frames=3)
    out = c.step(t + 0.01, FAR_TCP, 0.085)
    assert out.state is State.TRACKING and out.goal is c.goal
    assert out.target is not None and out.prediction is not None
    measured = [d for k, d in seen if k == "measured"]
    assert len(measured) == 3 and all(d["track"] == measured[0]["track"] for d in measured)
    assert any(k == "associated" for k, _ in seen)


# --- the intercept strategy: pre-shaped jaws, a capture-aware line 18, a descent that retreats ---

INTERCEPT = PAPER.model_copy(update={"strategy": "intercept", "refine_while_grasping": False,
                                     "preshape_margin_m": 0.02, "capture_sigma_along_m": 0.005,
                                     "capture_sigma_across_m": 0.003, "capture_sigma_yaw_deg": 5.0})


def wide(points, stamp_s: float, width: float, yaw: float = 0.0) -> PerceptionResult:
    r = result(points, stamp_s, yaw=yaw)
    r.grasps.grasp_group_array[:, 1] = width
    return r


@pytest.mark.parametrize("width, opening", [(0.03, 0.05), (0.075, 0.085)])
def test_intercept_opens_the_jaws_to_the_grasp_width_plus_the_margin_never_beyond_the_stroke(width, opening):
    c = make_ctrl(INTERCEPT)
    assert c.step(0.0, FAR_TCP, 0.085).gripper_width_m == pytest.approx(0.085)   # ready: open
    c.on_perception(wide([[0.5, 0.0, -0.2]], 0.0, width), 0.0, FAR_TCP)
    assert c.step(0.01, FAR_TCP, 0.085).gripper_width_m == pytest.approx(opening)
    paper = make_ctrl(PAPER)
    paper.on_perception(wide([[0.5, 0.0, -0.2]], 0.0, width), 0.0, FAR_TCP)
    assert paper.step(0.01, FAR_TCP, 0.085).gripper_width_m == pytest.approx(0.085)   # full stroke


def test_the_horizon_counts_the_travel_of_the_close_commanded():
    """From the pre-shaped opening the pads meet a 3 cm grasp after 2 cm of travel."""
    speed = GripperConfig().speed_m_s
    for cfg, travel in ((PAPER, 0.085 - 0.03), (INTERCEPT, 0.02)):
        c = make_ctrl(cfg)
        c.on_perception(wide([[0.5, 0.0, -0.2]], 0.0, 0.03), 0.0, FAR_TCP)
        assert c.horizon_s == pytest.approx(cfg.descend_time_s + travel / speed)


def test_line_18_waits_for_a_capture_it_believes_in():
    """On the grasp, jaws 2 cm wider than the body: intercept fires. Jaws pre-shaped to the
    body's width exactly leave no room for any error: line 18 holds."""
    g = np.array([0.5, 0.0, -0.2])
    tcp = base_T_tcp_from_grasp(top_down_grasp(g), DEPTH)
    c = make_ctrl(INTERCEPT)
    c.on_perception(wide([g], 0.0, 0.03), 0.0, tcp)
    assert c.state is State.GRASPING and c.capture_p >= INTERCEPT.capture_fire_p
    c = make_ctrl(INTERCEPT.model_copy(update={"preshape_margin_m": 0.0}))
    c.on_perception(wide([g], 0.0, 0.03), 0.0, tcp)
    assert c.state is State.TRACKING and c.capture_p < 0.1


def test_the_descent_retreats_without_closing_when_the_fish_turns_away():
    """Scripted: line 18 fires on a still fish; during the descent it darts 4 cm sideways, out
    of the committed jaws. The controller goes back to the pre-grasp, tracking, jaws open."""
    g = np.array([0.5, 0.0, -0.2])
    tcp = base_T_tcp_from_grasp(top_down_grasp(g), DEPTH)
    events = []
    c = make_ctrl(INTERCEPT)
    c.on_event = events.append
    c.on_perception(wide([g], 0.0, 0.03), 0.0, tcp)
    assert c.state is State.GRASPING
    above = tcp.copy()
    above[2, 3] += 0.03                                      # still on the way down: no close yet
    assert c.step(0.02, above, 0.05).gripper_action is None
    for k, dy in enumerate([0.02, 0.04, 0.04]):
        t = 0.033 * (k + 1)
        c.on_perception(wide([g + [0.0, dy, 0.0]], t, 0.03), t + 0.01, above)
        if c.state is not State.GRASPING:
            break
    assert c.state is State.TRACKING
    assert [e.kind for e in events][-1] == "descent_aborted"
    out = c.step(0.2, above, 0.05)
    assert out.gripper_action is None and out.gripper_width_m == pytest.approx(0.05)
    assert out.goal.base_T_tcp[2, 3] > tcp[2, 3] + 0.03 - 1e-9   # back up at the pre-grasp


# --- the timed close: the close timed to the descent, the TCP re-aiming until it leaves ---

TIMED = PAPER.model_copy(update={"strategy": "timed_close", "refine_while_grasping": False,
                                 "descend_time_s": 0.1, "timed_close_margin_m": 0.015})
SPEED = GripperConfig().speed_m_s


def test_the_timed_close_closes_at_line_18_re_aims_over_the_target_then_descends():
    """A still 3 cm grasp under the TCP: line 18 fires and the jaws close at once from full
    opening (0.367 s to contact). The TCP holds the pre-grasp and a frame that sees the fish
    1 cm further moves it along; the descent starts when the jaws are 0.1 s (the descent) from
    being 1.5 cm wider than the grasp, to a goal held still (no twist), and a frame after that
    no longer moves it."""
    g = np.array([0.5, 0.0, -0.2])
    tcp = base_T_tcp_from_grasp(top_down_grasp(g), DEPTH)
    pre = pregrasp_pose(tcp, TIMED.pregrasp_distance_m)
    c = make_ctrl(TIMED)
    c.on_perception(wide([g], 0.0, 0.03), 0.0, pre)
    assert c.state is State.GRASPING
    out = c.step(0.002, pre, 0.085)
    assert out.gripper_action == "close"
    assert c.jaws.contact_s(0.03) == pytest.approx(0.002 + (0.085 - 0.03) / SPEED)
    np.testing.assert_allclose(out.goal.base_T_tcp[:3, 3], pre[:3, 3], atol=1e-9)   # hovering
    c.on_perception(wide([g + [0.0, 0.01, 0.0]], 0.033, 0.03), 0.05, pre)
    assert c.goal.base_T_tcp[1, 3] > 0.005 and c.goal.base_T_tcp[2, 3] == pytest.approx(pre[2, 3])
    descent_s = (0.085 - 0.045) / SPEED - 0.1
    assert c.step(descent_s - 0.005, pre, 0.06).goal.base_T_tcp[2, 3] == pytest.approx(pre[2, 3])
    descending = c.step(descent_s + 0.002, pre, 0.05).goal
    down = descending.base_T_tcp
    assert down[2, 3] < pre[2, 3] - TIMED.pregrasp_distance_m + 1e-6   # the grasp itself
    assert not descending.twist.any()   # held still: the fish swims into the jaws
    c.on_perception(wide([g + [0.0, 0.03, 0.0]], descent_s, 0.03), descent_s + 0.01, pre)
    np.testing.assert_allclose(c.goal.base_T_tcp, down)


def test_a_timed_close_with_a_wide_margin_descends_at_once_and_the_close_waits():
    """5 cm of margin: the jaws may close only 0.5 cm before the TCP is down (0.033 s of a
    0.1 s descent), so the descent starts at line 18 and the close 0.067 s after it."""
    g = np.array([0.5, 0.0, -0.2])
    pre = pregrasp_pose(base_T_tcp_from_grasp(top_down_grasp(g), DEPTH), TIMED.pregrasp_distance_m)
    c = make_ctrl(TIMED.model_copy(update={"timed_close_margin_m": 0.05}))
    c.on_perception(wide([g], 0.0, 0.03), 0.0, pre)
    out = c.step(0.002, pre, 0.085)
    assert out.gripper_action is None and out.goal.base_T_tcp[2, 3] < pre[2, 3] - 0.03
    assert c.step(0.06, pre, 0.085).gripper_action is None
    assert c.step(0.068, pre, 0.085).gripper_action == "close"


@pytest.mark.parametrize("width, close_s, descend_s", [(0.03, 0.0, 0.04 / SPEED - 0.25),
                                                      (0.04, 0.25 - 0.03 / SPEED, 0.0)])
def test_the_default_timed_close_closes_first_for_a_thin_fish_and_descends_first_for_a_wide_one(
        width, close_s, descend_s):
    """The arm's 0.25 s descent, 1.5 cm of margin: for a 3 cm fish the jaws close 0.017 s
    before the descent; for a 4 cm one the close to 5.5 cm is shorter than the descent."""
    from dyngrasp.control.strategy import TimedCloseStrategy

    plan = TimedCloseStrategy(ControllerConfig(), GripperConfig()).schedule(0.085, width)
    assert (plan.close_s, plan.descend_s) == (pytest.approx(close_s), pytest.approx(descend_s))
    assert plan.contact_s == pytest.approx(close_s + (0.085 - width) / SPEED)


def test_a_timed_close_hovers_over_where_a_moving_fish_will_be_at_contact():
    """A fish swimming +y at 0.1 m/s: the hover goal is the pre-grasp over where it will be
    when the pads meet it, held still (no twist)."""
    c = make_ctrl(TIMED)
    v = np.array([0.0, 0.1, 0.0])
    g0 = np.array([0.5, -0.05, -0.2])
    for k in range(3):
        t = 0.033 * k
        c.on_perception(wide([g0 + v * t], t, 0.03), t, FAR_TCP)
    aim = pregrasp_pose(c.base_T_tcp_pred, TIMED.pregrasp_distance_m)
    t = 0.1
    c.on_perception(wide([g0 + v * t], t, 0.03), t, aim)
    assert c.state is State.GRASPING
    contact_s = t + (0.085 - 0.03) / SPEED
    fish_then = base_T_tcp_from_grasp(top_down_grasp(g0 + v * contact_s), DEPTH)
    np.testing.assert_allclose(c.goal.base_T_tcp[:2, 3], fish_then[:2, 3], atol=1e-6)
    assert not c.goal.twist.any()


def test_a_wider_fish_seen_while_hovering_brings_the_descent_forward():
    """The jaws must still be 1.5 cm wider than the fish when the TCP gets down: a frame that
    measures 4 cm instead of 3 moves the descent 1 cm of travel (0.067 s) earlier."""
    g = np.array([0.5, 0.0, -0.2])
    pre = pregrasp_pose(base_T_tcp_from_grasp(top_down_grasp(g), DEPTH), TIMED.pregrasp_distance_m)
    c = make_ctrl(TIMED)
    c.on_perception(wide([g], 0.0, 0.03), 0.0, pre)
    c.step(0.002, pre, 0.085)
    before = c._descend_at_s
    c.on_perception(wide([g], 0.033, 0.04), 0.04, pre)
    assert c.track.width == pytest.approx(0.04)
    assert c._descend_at_s == pytest.approx(before - 0.01 / SPEED)


def test_a_strategy_change_waits_for_the_grasp_under_way():
    """Reconfigured to paper while a timed close hovers: it closes and descends on its own
    schedule, and the next attempt is paper's."""
    g = np.array([0.5, 0.0, -0.2])
    pre = pregrasp_pose(base_T_tcp_from_grasp(top_down_grasp(g), DEPTH), TIMED.pregrasp_distance_m)
    c = make_ctrl(TIMED)
    c.on_perception(wide([g], 0.0, 0.03), 0.0, pre)
    c.configure(PAPER)
    assert c.step(0.002, pre, 0.085).gripper_action == "close"
    assert c.step(0.2, pre, 0.06).goal.base_T_tcp[2, 3] < pre[2, 3] - 0.03   # its descent
    c.step(0.7, pre, 0.0)                    # closed on nothing: lifting, then a miss
    c.step(0.71, pre, 0.0)
    assert c.state is State.READY and c.strategy.times_close is False


@pytest.mark.parametrize("margin, delay", [(0.015, 0.055 / SPEED), (0.05, 0.1 - 0.005 / SPEED + 0.055 / SPEED)])
def test_the_timed_close_horizon_is_its_contact_time(margin, delay):
    c = make_ctrl(TIMED.model_copy(update={"timed_close_margin_m": margin}))
    c.on_perception(wide([[0.5, 0.0, -0.2]], 0.0, 0.03), 0.0, FAR_TCP)
    assert c.horizon_s == pytest.approx(delay)


def test_a_bad_strategy_or_predictor_name_is_a_config_error_naming_the_field():
    from dyngrasp.config import parse_config
    from dyngrasp.exceptions import ConfigError

    with pytest.raises(ConfigError, match="strategy"):
        parse_config({"controller": {"strategy": "grab"}}, source="test")
    with pytest.raises(ConfigError, match="predictor"):
        parse_config({"controller": {"predictor": "lstm"}}, source="test")
