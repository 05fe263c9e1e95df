import mujoco
import numpy as np

from robots import mjcf_path
from robots.gripper import base_T_grasp_from_tcp, base_T_tcp_from_grasp
from robots.model import ARM_JOINTS
from sim_fish.camera import MJCAM_R_CVCAM


def test_mujoco_and_pinocchio_fk_agree(robot, rng):
    m = mujoco.MjModel.from_xml_path(str(mjcf_path()))
    d = mujoco.MjData(m)
    adr = [m.joint(n).qposadr[0] for n in ARM_JOINTS]
    tcp, cam_site, cam = m.site("tcp").id, m.site("wrist_cam").id, m.camera("wrist_cam").id
    worst_p, worst_R = 0.0, 0.0
    for _ in range(1000):
        q = robot.random_configuration(rng)
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        T = robot.base_T_tcp(q)
        worst_p = max(worst_p, np.abs(T[:3, 3] - d.site_xpos[tcp]).max())
        worst_R = max(worst_R, np.abs(T[:3, :3] - d.site_xmat[tcp].reshape(3, 3)).max())
        Tc = robot.base_T_cam(q)
        worst_p = max(worst_p, np.abs(Tc[:3, 3] - d.site_xpos[cam_site]).max())
        # The OpenCV camera site and the MuJoCo camera differ by the fixed flip only.
        R_cv = d.cam_xmat[cam].reshape(3, 3) @ MJCAM_R_CVCAM
        worst_R = max(worst_R, np.abs(Tc[:3, :3] - R_cv).max())
    assert worst_p < 1e-9
    assert worst_R < 1e-4  # the xyaxes in the MJCF are written with 5 digits


def test_limits_from_the_description(robot):
    assert robot.nq == 7
    np.testing.assert_allclose(robot.q_min[0], -2.7925)
    np.testing.assert_allclose(robot.q_max[5], 4.5379)
    np.testing.assert_allclose(robot.v_max[4], 4.8869)
    assert robot.tau_max[0] == 123 and robot.tau_max[6] == 39


def test_home_and_ready_are_away_from_singularities(robot):
    for q in (robot.q_home, robot.q_ready):
        assert robot.within_limits(q, margin=0.1)
        assert np.linalg.cond(robot.jacobian(q)) < 15
    assert robot.base_T_tcp(robot.q_home)[2, 2] < -0.95           # tool down at home
    assert robot.base_T_cam(robot.q_ready)[2, 2] < -0.999         # camera down at ready


def test_camera_looks_along_the_approach(robot):
    q = robot.q_ready
    z_tcp = robot.base_T_tcp(q)[:3, 2]
    z_cam = robot.base_T_cam(q)[:3, 2]
    angle = np.degrees(np.arccos(np.clip(z_tcp @ z_cam, -1, 1)))
    assert 25 < angle < 40  # tilted toward the fingers, not away


def test_grasp_frame_round_trip(rng):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=1).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    tcp = base_T_tcp_from_grasp(T, 0.02)
    # TCP z is the grasp approach (x), TCP y the closing direction, fingertips `depth` ahead.
    np.testing.assert_allclose(tcp[:3, 2], T[:3, 0], atol=1e-12)
    np.testing.assert_allclose(tcp[:3, 1], T[:3, 1], atol=1e-12)
    np.testing.assert_allclose(tcp[:3, 3], T[:3, 3] + 0.02 * T[:3, 0], atol=1e-12)
    np.testing.assert_allclose(base_T_grasp_from_tcp(tcp, 0.02), T, atol=1e-12)
