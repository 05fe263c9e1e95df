import numpy as np
import pytest

from dyngrasp.config import CellConfig, RobotConfig, CameraConfig, CameraNoiseConfig
from sim_fish.camera import intrinsics
from dyngrasp.perception.cloud import back_project
from sim_fish.scene import FISH_SHAPES
from sim_fish.tank import FishTank


@pytest.mark.slow
def test_fish_stay_in_the_tank_upright_and_finite_for_ten_minutes(cfg):
    tank = FishTank(cfg, seed=11)
    t_cfg = cfg.sim.tank
    lo = np.array(t_cfg.center_xy) - np.array(t_cfg.size_xy) / 2
    hi = np.array(t_cfg.center_xy) + np.array(t_cfg.size_xy) / 2
    speeds, visited = [], set()
    for _ in range(600):
        tank.step(1000)
        for f in tank.truth.fish():
            p = f.world_T_fish[:3, 3]
            assert np.isfinite(f.world_T_fish).all() and np.isfinite(f.velocity).all()
            assert np.all(p[:2] > lo) and np.all(p[:2] < hi), f"fish {f.fish_id} left the tank"
            assert t_cfg.floor_z < p[2] < t_cfg.water_z + 0.01
            assert f.world_T_fish[2, 2] > 0.9, f"fish {f.fish_id} is not upright"
            speeds.append(np.linalg.norm(f.velocity[:2]))
            visited.add((f.fish_id, int((p[0] - lo[0]) / 0.1), int((p[1] - lo[1]) / 0.1)))
    speeds = np.array(speeds)
    assert 0.03 < speeds.mean() < 0.2 and speeds.max() < 0.3
    assert np.mean(speeds < 0.02) < 0.2  # they swim most of the time, but not always
    # they explore the tank rather than stick to a wall
    assert len({(x, y) for _, x, y in visited}) >= 0.8 * 5 * 8
    tank.close()


def test_school_has_three_kinds_and_identical_pairs(cfg):
    tank = FishTank(cfg, seed=0)
    shapes = [tank.shape_of(i) for i in range(cfg.sim.fish.count)]
    assert len(set(shapes)) == len(FISH_SHAPES) == 3
    assert max(shapes.count(s) for s in shapes) >= 2
    for s in FISH_SHAPES:
        assert 0.08 <= 2 * s.half_size[0] <= 0.12 + 1e-9
    tank.close()


def test_arm_holds_the_ready_pose_with_gravity_compensation(cfg):
    tank = FishTank(cfg, seed=0)
    q0 = tank.arm.q
    tank.step(2000)
    assert np.abs(tank.arm.q - q0).max() < 2e-3
    tank.close()


def test_gripper_closes_at_the_configured_speed_and_force(cfg):
    """The 2F-85 at 150 mm/s: the 85 mm stroke in 0.57 s; from a pre-shaped 4 cm, 0.27 s."""
    for start, expect in ((None, 0.085 / 0.15), (0.04, 0.04 / 0.15)):
        tank = FishTank(cfg, seed=0)
        if start is not None:
            tank.gripper.command_width(start)
            tank.step(1000)
        tank.gripper.close()
        widths = []
        for _ in range(1000):
            tank.step(1)
            widths.append(tank.gripper.width)
        closed = np.array(widths) < 0.002
        assert closed.any()
        assert np.argmax(closed) * tank.dt_s == pytest.approx(expect, abs=0.06)
        tank.close()
    ids = tank.gripper.act_ids
    assert np.allclose(tank.model.actuator_forcerange[ids], [[-20, 20]] * 2)


@pytest.mark.parametrize("renderer", ["gl", "raycast"])
def test_camera_frame_is_consistent_with_the_scene(renderer):
    from sim_fish.camera import gl_available

    if renderer == "gl" and not gl_available():
        pytest.skip("no offscreen GL here")
    cfg = CellConfig(robot=RobotConfig(camera=CameraConfig(renderer=renderer),
                                       camera_noise=CameraNoiseConfig(enabled=False)))
    tank = FishTank(cfg, seed=2)
    frame = tank.capture()
    assert frame.rgb.shape == (240, 320, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (240, 320) and frame.depth.dtype == np.float32
    np.testing.assert_allclose(frame.K, intrinsics(cfg.robot.camera))
    # Points of the tank floor and walls, moved to the world, lie inside the tank's box.
    pts = back_project(frame.depth, frame.K).reshape(-1, 3)
    pts = pts[frame.depth.ravel() > 0.2]   # nearer are the gripper's own fingertips
    world = pts @ frame.base_T_cam[:3, :3].T + frame.base_T_cam[:3, 3]
    in_tank = world[world[:, 2] > cfg.sim.tank.floor_z - 0.05]
    assert len(in_tank) > 0.3 * len(world)
    assert in_tank[:, 2].max() < cfg.sim.tank.water_z + 0.11
    tank.close()


def test_gl_and_raycast_depth_agree():
    from sim_fish.camera import gl_available

    if not gl_available():
        pytest.skip("no offscreen GL here")
    depths = []
    for renderer in ("gl", "raycast"):
        cfg = CellConfig(robot=RobotConfig(camera=CameraConfig(renderer=renderer),
                                           camera_noise=CameraNoiseConfig(enabled=False)))
        tank = FishTank(cfg, seed=2)
        depths.append(tank.capture().depth)
        tank.close()
    both = (depths[0] > 0) & (depths[1] > 0)
    assert ((depths[0] > 0) == (depths[1] > 0)).mean() > 0.97
    assert np.median(np.abs(depths[0][both] - depths[1][both])) < 2e-3


def test_noise_is_seeded_and_configurable():
    def frame(seed, enabled=True):
        cfg = CellConfig(robot=RobotConfig(camera=CameraConfig(renderer="raycast"),
                                           camera_noise=CameraNoiseConfig(enabled=enabled)))
        tank = FishTank(cfg, seed=seed)
        f = tank.capture()
        tank.close()
        return f.depth

    a, b, clean = frame(4), frame(4), frame(4, enabled=False)
    np.testing.assert_array_equal(a, b)
    valid = (a > 0) & (clean > 0)
    err = np.abs(a[valid] - clean[valid])
    assert 0.001 < np.median(err) < 0.01  # flying pixels make the tail heavy, not the median
    assert (a == 0).mean() > (clean == 0).mean()  # dropouts


def test_one_pass_rgbd_matches_mujocos_two_pass_renderer(cfg):
    import mujoco

    from sim_fish.camera import gl_available

    if not gl_available():
        pytest.skip("no offscreen GL here")
    tank = FishTank(cfg, seed=3)
    tank.step(200)
    cam = tank.camera
    rgb, depth = cam._renderer.render(tank.data)
    ref = mujoco.Renderer(tank.model, cfg.robot.camera.height_px, cfg.robot.camera.width_px)
    ref.update_scene(tank.data, cam.cam_id, scene_option=cam._renderer.option)
    np.testing.assert_array_equal(rgb, ref.render())
    ref.enable_depth_rendering()
    ref.update_scene(tank.data, cam.cam_id, scene_option=cam._renderer.option)
    np.testing.assert_allclose(depth, ref.render(), rtol=1e-6)
    ref.close()
    tank.close()


def test_steps_in_one_call_equal_steps_one_at_a_time(cfg):
    a, b = FishTank(cfg, seed=5), FishTank(cfg, seed=5)
    q = a.arm.q + 0.05
    for tank in (a, b):
        tank.arm.command(q, np.zeros(7))
    a.step(137)
    for _ in range(137):
        b.step(1)
    for tank in (a, b):
        tank.gripper.close()   # a moving gripper ramps its setpoint every step
    a.step(45)
    for _ in range(45):
        b.step(1)
    assert a.time_s == b.time_s
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    np.testing.assert_array_equal(a.data.qvel, b.data.qvel)
    a.close()
    b.close()


def test_arm_driver_applies_the_joint_pd_inside_mujoco(cfg):
    import mujoco

    tank = FishTank(cfg, seed=0)
    arm = tank.arm
    rng = np.random.default_rng(0)
    tank.data.qvel[arm.dof_adr] = rng.uniform(-0.5, 0.5, 7)
    q_cmd, qd_cmd = arm.q + rng.uniform(-0.02, 0.02, 7), rng.uniform(-0.3, 0.3, 7)
    arm.command(q_cmd, qd_cmd)
    mujoco.mj_forward(tank.model, tank.data)
    tau = arm.kp * (q_cmd - arm.q) + arm.kd * (qd_cmd - arm.qd)
    np.testing.assert_allclose(tank.data.actuator_force[arm.act_ids],
                               np.clip(tau, -arm.tau_max, arm.tau_max), rtol=1e-9, atol=1e-9)
    arm.command(arm.q + 1.0, np.zeros(7))   # far off: the torque saturates at the limit
    mujoco.mj_forward(tank.model, tank.data)
    np.testing.assert_allclose(np.abs(tank.data.actuator_force[arm.act_ids]), arm.tau_max)
    tank.close()


def test_noise_drops_grazing_returns_and_keeps_frontal_ones():
    from sim_fish.noise import L515Noise

    K = np.array([[200.0, 0.0, 80.0], [0.0, 200.0, 60.0], [0.0, 0.0, 1.0]])
    noise = L515Noise(CameraNoiseConfig(), np.random.default_rng(0))
    frontal = np.full((120, 160), 0.5, dtype=np.float32)
    # A plane seen at 85 deg near the image centre: Z = d / (sin(th) rx + cos(th)).
    th, rx = np.radians(85.0), (np.arange(160) - 80.0) / 200.0
    steep = np.repeat((0.1 / (np.sin(th) * rx + np.cos(th)))[None, :], 120, 0).astype(np.float32)
    centre = slice(75, 85)                                      # |rx| < 0.03: 83-87 deg
    assert (noise.apply(frontal, K) == 0).mean() < 0.02        # the random low-return dropouts
    assert (noise.apply(steep, K)[:, centre] == 0).mean() > 0.98   # beyond 78 deg of incidence
    below = np.zeros(frontal.shape, dtype=bool)
    below[:60] = True                                           # under the water: 60% return
    under = noise.apply(frontal, K, below)
    assert 0.5 < (under[:60] == 0).mean() < 0.7 and (under[60:] == 0).mean() < 0.02


def test_the_self_filter_removes_fingers_closed_to_6_cm():
    """Fingers closed to 6 cm (a timed close still looking, intercept's pre-shaped ones) stand
    1.5 cm inside boxes made for open fingers: the default boxes reach in that far, so the wrist
    camera does not see its own fingers as objects next to the target."""
    from dyngrasp.config import BoxConfig
    from dyngrasp.perception.cloud import cloud_from_rgbd, outside_boxes
    from robots.model import RobotModel

    cfg = CellConfig.model_validate({"sim": {"fish": {"count": 0}}})
    boxes = cfg.perception.self_filter_tcp
    open_only = (BoxConfig(min_xyz=(-0.016, 0.0375, -0.0525), max_xyz=(0.016, 0.0555, 0.005)),
                 BoxConfig(min_xyz=(-0.016, -0.0555, -0.0525), max_xyz=(0.016, -0.0375, 0.005)),
                 boxes[2])
    tank = FishTank(cfg, seed=0)
    tank.gripper.command_width(0.06)
    tank.step(1500)
    f = tank.capture()
    tank.close()
    c = cloud_from_rgbd(f.rgb, f.depth, f.K, 0.1, 3.0)
    near = c.points[:, 2] < 0.25          # the fingers, below the camera
    tcp_T_cam = RobotModel(cfg.robot).tcp_T_cam
    left = {name: int((near & outside_boxes(c.points, tcp_T_cam, b)).sum())
            for name, b in (("default", boxes), ("open only", open_only))}
    assert left["open only"] > 0.5 * near.sum()        # boxes for open fingers miss them
    assert left["default"] < 0.05 * near.sum()


def test_two_fish_lifted_side_by_side_in_one_close_are_both_caught():
    """Each pad on a different fish, both 5 cm above the water for a second: two catches. A
    fish on one pad alone, or on the outside of the grasp with no fish on the other pad, is
    not held."""
    tank = FishTank(CellConfig.model_validate({"sim": {"fish": {"count": 3}}}), seed=0)
    det = tank.catches
    det.touching = lambda: ({0}, {1})
    tank.data.xpos[det.school.body_ids, 2] = tank.cfg.sim.tank.water_z + 0.1
    assert det.held() == {0, 1}
    assert det.update(0.0) == [] and det.update(1.01) == [0, 1]
    det.touching = lambda: ({2}, set())
    assert det.held() == set() and det.update(2.0) == [] and det.update(3.1) == []
    tank.close()
