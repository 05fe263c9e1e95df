"""Typed, validated configuration. Configs are data: loaded and checked once, then passed down.

Every section has the paper's numbers (or the ones measured here) as defaults, so an empty YAML file is a
valid cell. An unknown or out-of-range field raises ConfigError naming the file and the field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from dyngrasp.exceptions import ConfigError

PositiveFloat = Annotated[float, Field(gt=0)]
Vec3 = tuple[float, float, float]
Joint7 = tuple[float, float, float, float, float, float, float]


def default_tracker(perception: str, association_weights: bool = True) -> str:
    """The tracker a perception gets when none is named: association where the learned module
    gives feature vectors to compare (with association weights), nearest otherwise."""
    return "association" if perception == "learned" and association_weights else "nearest"


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _partial_sections_keep_their_defaults(cls, data: Any) -> Any:
        """A section whose default is tuned (not its class's) and that a config gives in part
        keeps the tuned values of the fields it leaves out: `controller.kalman: {accel_noise:
        1.0}` changes one field of the camera filter, not the whole filter back to the class's."""
        if not isinstance(data, dict):
            return data
        out = dict(data)
        for name, field in cls.model_fields.items():
            given, default = out.get(name), field.default
            if isinstance(given, dict) and isinstance(default, BaseModel) and default != type(default)():
                out[name] = {**default.model_dump(), **given}
        return out


# --- robot -----------------------------------------------------------------------------------


class GripperConfig(_Section):
    """Robotiq 2F-85-like parallel gripper."""

    max_width_m: float = Field(0.085, gt=0, le=0.085, description="Full stroke (m).")
    force_n: float = Field(20.0, gt=0, le=235, description="Closing force limit per finger (N).")
    speed_m_s: float = Field(0.15, ge=0.02, le=0.15, description=(
        "Closing speed of the opening (m/s): the 2F-85 moves 20-150 mm/s, so a full stroke "
        "takes 0.57 s at its fastest."))

    pad_length_m: float = Field(0.022, gt=0, le=0.1, description=(
        "The pads' length along the jaw, across the closing axis (m)."))

    def travel_time_s(self, from_m: float, to_m: float) -> float:
        """Seconds for the opening to go from from_m to to_m (m) at speed_m_s."""
        return abs(float(from_m) - float(to_m)) / self.speed_m_s

    def contact_travel_s(self, from_m: float, width_m: float) -> float:
        """Seconds from an opening of from_m (m) until the pads touch a body width_m wide."""
        return self.travel_time_s(from_m, min(width_m, from_m))


class CameraConfig(_Section):
    """L515-like wrist camera (intrinsics follow from the size and the vertical field of view)."""

    width_px: int = Field(320, ge=16, le=1920)
    height_px: int = Field(240, ge=16, le=1080)
    fovy_deg: float = Field(55.0, gt=10, lt=120, description="Vertical field of view (deg).")
    rate_hz: float = Field(30.0, gt=0, le=120)
    min_range_m: float = Field(0.1, ge=0, lt=1.0, description="Closer returns are dropped (m).")
    max_range_m: float = Field(3.0, gt=0.2, le=10.0)
    renderer: Literal["auto", "gl", "raycast"] = Field(
        "auto", description="gl: MuJoCo renderer (MUJOCO_GL=egl); raycast: GL-free mj_multiRay."
    )
    trigger: Literal["free", "perception"] = Field("perception", description=(
        "perception: the perception node asks for each frame when it is ready for one (the "
        "camera's trigger mode; at most rate_hz), so no frame waits for it; a free-running "
        "camera that ignores the asking still works, each frame then waiting for the next. "
        "free: perception takes the newest of frames every 1 / rate_hz."))


class CameraNoiseConfig(_Section):
    """L515-like depth noise; sigma(z) = sigma_base_m + sigma_quadratic * z^2."""

    enabled: bool = True
    sigma_base_m: float = Field(0.002, ge=0, le=0.05)
    sigma_quadratic: float = Field(0.003, ge=0, le=0.1, description="Growth with range (1/m).")
    bias_sigma_m: float = Field(0.002, ge=0, le=0.05, description="Per-frame depth bias (m).")
    grazing_dropout_deg: float = Field(78.0, gt=0, le=90, description="Incidence beyond this drops.")
    random_dropout: float = Field(0.005, ge=0, le=1, description="Low-return dropout probability.")
    water_dropout: float = Field(0.6, ge=0, le=1, description="Dropout probability below the surface.")
    flying_pixel_prob: float = Field(0.3, ge=0, le=1, description="Mixed depth at depth edges.")
    edge_threshold_m: float = Field(0.02, gt=0, le=1)


class RobotConfig(_Section):
    """The arm, its gripper and its wrist camera."""

    mjcf: str = Field("rizon4/rizon4.xml", description="Path relative to the robots package.")
    q_home: Joint7 = (0.0, -0.70, 0.0, 1.57, 0.0, 0.70, 0.0)
    # The wrist camera 0.6 m above the water over the tank centre, looking straight down: the
    # 70 x 55 deg view covers the whole 0.8 x 0.5 m water surface (condition number ~9).
    q_ready: Joint7 = (0.142, -0.311, 0.040, 1.560, 0.091, -0.269, 0.182)
    gripper: GripperConfig = GripperConfig()
    camera: CameraConfig = CameraConfig()
    camera_noise: CameraNoiseConfig = CameraNoiseConfig()


# --- simulated world -------------------------------------------------------------------------


class TankConfig(_Section):
    """Fish tank in the robot base frame (m)."""

    center_xy: tuple[float, float] = (0.43, 0.0)
    size_xy: tuple[PositiveFloat, PositiveFloat] = (0.5, 0.8)
    floor_z: float = -0.40
    water_depth: float = Field(0.25, gt=0.05, le=1.0)
    wall_height_above_water: float = Field(0.05, ge=0)
    bin_center_xy: tuple[float, float] = (0.30, 0.57)  # beside the tank, inside the workspace
    bin_size_xy: tuple[PositiveFloat, PositiveFloat] = (0.30, 0.22)
    fluid_density: float = Field(1000.0, ge=0)
    fluid_viscosity: float = Field(0.0009, ge=0)
    # The open pads reach 5 cm either side of the TCP: nearer a wall a finger meets the wall or
    # a fish turning away from it.
    target_margin_m: float = Field(0.06, ge=0, description=(
        "The simulated cell's task region is the water volume shrunk by this at the walls."))

    @property
    def water_z(self) -> float:
        return self.floor_z + self.water_depth


class FishConfig(_Section):
    """Robot fish: dynamic free bodies with thrust along their heading."""

    count: int = Field(8, ge=0, le=24)
    max_speed_mps: float = Field(0.2, ge=0, le=1.0, description="Before speed_scale.")
    speed_scale: float = Field(1.0, ge=0, le=3.0)
    friction: float = Field(0.2, gt=0, le=2.0, description="Sliding friction mu of fish skin.")
    change_interval_s: tuple[PositiveFloat, PositiveFloat] = (0.5, 2.0)
    max_thrust_n: float = Field(0.08, gt=0, le=2.0)
    swim_depth_m: tuple[float, float] = Field(
        (0.012, 0.03), description="Depth range of the fish centre below the surface (m)."
    )
    wall_margin_m: float = Field(0.07, ge=0)
    colors: list[Vec3] | None = Field(None, description=(
        "RGB in [0, 1] of each kind of fish (clownfish, bluetang, goldfish, in turn); None: "
        "their own orange, blue and yellow."))

    @model_validator(mode="after")
    def _ranges(self) -> FishConfig:
        if self.colors is not None and (len(self.colors) == 0 or any(
                not 0 <= v <= 1 for c in self.colors for v in c)):
            raise ValueError("colors: one or more RGB triples, each value in [0, 1]")
        if self.change_interval_s[0] > self.change_interval_s[1]:
            raise ValueError("change_interval_s must be (min, max)")
        if self.swim_depth_m[0] > self.swim_depth_m[1]:
            raise ValueError("swim_depth_m must be (min, max)")
        return self


class SimConfig(_Section):
    """Physics of the simulated cell."""

    timestep_s: float = Field(0.001, gt=0, le=0.004, description="Above 4 ms wet fish slip out.")
    noslip_iterations: int = Field(2, ge=0, le=10)
    impratio: float = Field(10.0, ge=1)
    integrator: Literal["Euler", "implicitfast", "implicit", "RK4"] = Field(
        "Euler", description="MuJoCo integrator. Euler (joint damping implicit) is 3x cheaper "
        "than implicitfast here, which differentiates the fish's fluid drag every step.")
    tank: TankConfig = TankConfig()
    fish: FishConfig = FishConfig()


# --- motion stack ----------------------------------------------------------------------------


class ArmDriverConfig(_Section):
    """Joint PD around the commanded trajectory, with gravity compensation, at the physics rate."""

    kp: Joint7 = (3000.0, 3000.0, 1500.0, 1500.0, 500.0, 500.0, 200.0)
    kd: Joint7 = (60.0, 60.0, 35.0, 35.0, 12.0, 12.0, 6.0)


class IKConfig(_Section):
    """Damped least squares IK on the TCP frame."""

    damping_min: float = Field(1e-4, ge=0, description="lambda^2 far from singularities.")
    damping_max: float = Field(0.02, gt=0, description="lambda^2 at a singularity.")
    manipulability_threshold: float = Field(0.01, gt=0, description="Below it damping grows.")
    posture_gain: float = Field(0.05, ge=0, le=1, description="Nullspace pull toward q_ready.")
    joint_margin_rad: float = Field(0.1, ge=0, le=0.5)
    max_iterations: int = Field(200, ge=1)
    restarts: int = Field(30, ge=0, le=1000, description="Random seeds tried after q0 fails.")
    tolerance_m: float = Field(1e-4, gt=0)
    tolerance_rad: float = Field(1e-3, gt=0)
    max_step_rad: float = Field(0.3, gt=0, description="Per-iteration joint step clamp.")


class WorkspaceConfig(_Section):
    """Axis-aligned box in the base frame that TCP targets are clamped into (m)."""

    min_xyz: Vec3 = (0.12, -0.45, -0.30)
    max_xyz: Vec3 = (0.72, 0.65, 0.55)

    @model_validator(mode="after")
    def _ordered(self) -> WorkspaceConfig:
        if any(lo >= hi for lo, hi in zip(self.min_xyz, self.max_xyz)):
            raise ValueError("min_xyz must be below max_xyz on every axis")
        return self


class ServoConfig(_Section):
    """Ruckig + IK servo with MoveIt-Servo-like safety."""

    rate_hz: float = Field(500.0, gt=10, le=2000)
    velocity_scale: float = Field(0.8, gt=0, le=1.0, description="Fraction of joint velocity limits.")
    max_acceleration: Joint7 = (8.0, 8.0, 10.0, 10.0, 15.0, 15.0, 15.0)
    max_jerk: Joint7 = (200.0, 200.0, 250.0, 250.0, 400.0, 400.0, 400.0)
    max_linear_speed_mps: float = Field(0.5, gt=0, le=2.0, description="TCP reference speed cap.")
    max_linear_acceleration_mps2: float = Field(1.5, gt=0, le=20.0, description="TCP reference accel cap.")
    max_angular_speed_rps: float = Field(3.0, gt=0, le=10.0, description="TCP reference turn-rate cap.")
    ik_iterations_per_tick: int = Field(1, ge=1, le=20)
    stale_timeout_s: float = Field(0.1, gt=0, description="Older targets -> decelerate and hold.")
    deadband_rad: float = Field(1e-6, ge=0)
    posture_gain_per_s: float = Field(0.5, ge=0, le=20, description="Nullspace posture rate (1/s).")
    position_gain_per_s: float = Field(10.0, gt=0, le=20, description="P gain on the IK solution (1/s).")
    singularity_slowdown_cond: float = Field(17.0, gt=1)
    singularity_halt_cond: float = Field(30.0, gt=1)
    leaving_singularity_factor: float = Field(2.0, ge=1)
    workspace: WorkspaceConfig = WorkspaceConfig()

    @model_validator(mode="after")
    def _singularity_order(self) -> ServoConfig:
        if self.singularity_slowdown_cond >= self.singularity_halt_cond:
            raise ValueError("singularity_slowdown_cond must be below singularity_halt_cond")
        return self


class IMMConfig(_Section):
    """The interacting-multiple-model predictor (`predictor: imm`): the Kalman filter's
    cruise model (its own process noise) beside a manoeuvre model that lets speed and yaw rate
    change fast, mixed by how well each explained the last measurements. Measurement noise,
    gating and the extrapolation along the body come from `kalman`."""

    turn_accel_noise: float = Field(1.5, gt=0, description="Manoeuvre model: m/s^2.")
    turn_yaw_accel_noise: float = Field(8.0, gt=0, description="Manoeuvre model: rad/s^2.")
    switch_p: float = Field(0.05, gt=0, lt=0.5, description="Chance of a model change per update.")
    turn_p0: float = Field(0.2, gt=0, lt=1, description="Manoeuvre model's weight at a track's start.")


class KalmanConfig(_Section):
    """filterpy Kalman filter on grasp position and yaw."""

    model: Literal["cv", "ca"] = Field("cv", description="Constant velocity or acceleration.")
    motion: Literal["free", "along_axis"] = Field("free", description=(
        "How a prediction extrapolates: free, the filter's velocity as it is; along_axis, its "
        "horizontal part along the tracked yaw axis, on the arc the yaw rate turns that axis "
        "through (a fish swims along its body: its sideways speed is ~0; the ca model's "
        "acceleration then counts in height only)."))
    accel_noise: float = Field(1.5, gt=0, description="Process noise (m/s^2 for cv, m/s^3 for ca).")
    z_accel_noise: float = Field(0.3, gt=0, description=(
        "Process noise on height: fish keep their depth, a grasp's height jitters with the view."))
    yaw_accel_noise: float = Field(6.0, gt=0, description="Process noise on yaw (rad/s^2).")
    position_noise_m: float = Field(0.004, gt=0)
    across_noise_m: float | None = Field(None, gt=0, description=(
        "Horizontal measurement noise across the measured yaw axis (position_noise_m is then "
        "along it and vertical): a partly seen long object's centre slides along its length, "
        "not across it. None: isotropic."))
    yaw_noise_rad: float = Field(0.06, gt=0)
    gate_chi2: float = Field(16.3, gt=0, description="Mahalanobis^2 gate (chi2, 4 dof, 99.7%).")
    max_gated: int = Field(3, ge=1, description="Consecutive outliers that restart the filter.")
    speed_noise_mps: float | None = Field(None, gt=0, le=1, description=(
        "Noise of a speed measurement along the object's axis (m/s), from the motion of the "
        "ends of its cloud segment seen in two frames (`control/centring.py`). None: speeds "
        "are not measured, only positions."))
    speed_gate_chi2: float = Field(9.0, gt=0, description="Mahalanobis^2 gate of a speed (1 dof).")


class AssociationTrackerConfig(_Section):
    """`--tracker association`: the paper's cosine correspondence to the last frame's target
    feature, optionally gated by where the predictor expects the target."""

    gate: bool = Field(True, description=(
        "Only grasps within gate_m of the predicted target compete (beyond the paper: stops "
        "switches between two similar fish)."))
    gate_m: float = Field(0.03, gt=0, le=1.0, description=(
        "Gate radius about the prediction (m): 3 cm, the tolerance a track is judged by; 5 cm "
        "let the track slide along a fish that geometry_v4 calls graspable end to end."))
    min_similarity: float = Field(0.5, ge=-1, le=1, description=(
        "Best cosine correspondence below this: the target is not in the frame."))


class ControllerConfig(_Section):
    """Algorithm 1 (the paper's dynamic grasping loop); defaults are the paper's numbers."""

    perception: Literal["oracle", "analytic", "learned"] = Field("learned", description=(
        "What the controller sees: learned (the trained geometry module on the wrist camera's "
        "RGB-D, the product), analytic (no training), or oracle (simulator truth: a baseline "
        "and upper bound, never the product)."))
    tracker: Literal["nearest", "association"] = Field(None, description=(
        "How the target grasp is kept from frame to frame. None: association with learned "
        "perception and its association_weights (it compares their feature vectors), nearest "
        "otherwise."))
    predictor: Literal["momentum", "kalman", "imm"] = "kalman"
    buffer_size: int = Field(10, ge=2, le=100, description="Selected grasps kept (paper: 10).")
    pregrasp_distance_m: float = Field(0.035, ge=0, le=0.2, description="d_pregrasp (paper: 3.5 cm).")
    approach_cone: float = Field(1.5, ge=0, le=10, description=(
        "Pre-grasp raised by this times the TCP's horizontal miss beyond trigger_xy_distance_m "
        "(a cone over the target): a wrist camera keeps the target in view until the TCP is "
        "over it. 0: the paper's."))
    approach_cone_max_m: float = Field(0.25, ge=0, le=1, description="Most the cone raises it.")
    grasp_top_down: bool = Field(True, description=(
        "Execute each grasp straight down at its closing direction's yaw (the grasp point "
        "kept): the pre-grasp is top-down, and turning to a tilted grasp during the short "
        "descent moves the wrist faster than the arm follows (the TCP lagged its reference "
        "by 2-3 cm and a finger landed on the fish). False: the paper's, the detected tilt."))
    object_centre: bool = Field(True, description=(
        "Measure the tracked grasp at the centre of its object, not where it lies: a single "
        "grasp slides along a moving body from frame to frame. False: the paper's."))
    object_seen_end: bool = Field(True, description=(
        "A segment that the edge of view cuts at one end (a wrist "
        "camera close over a long object) is centred from its seen end and the object's length "
        "in this track's uncut views; its centroid would slide toward the seen end."))
    speed_max_gap_s: float = Field(0.25, gt=0, le=2, description=(
        "With a filter's speed_noise_mps: two segments of the tracked object at most this far "
        "apart in time measure its speed (the ends seen in both)."))
    object_link_m: float = Field(0.03, gt=0, le=0.2, description="Grasps this close are one object.")
    object_radius_m: float = Field(0.06, gt=0, le=0.5, description="An object reaches no farther.")
    wrist_yaw_limit_deg: float = Field(100.0, ge=30, le=175, description=(
        "Tool yaw kept within this of the ready pose's (the other half turn past it): the "
        "wrist joint's stops, with room for the base joint's share."))
    trigger_distance_m: float = Field(0.055, gt=0, description="delta_t (paper: 5.5 cm).")
    trigger_xy_distance_m: float = Field(0.02, gt=0, description="delta_t_xOy (paper: 2 cm).")
    trigger_angle_deg: float = Field(20.0, gt=0, le=180, description="delta_R (paper: 20 deg).")
    trigger_min_updates: int = Field(5, ge=0, le=100, description=(
        "Line 18 waits until the track has had this many measurements (its velocity settled). "
        "0: the paper's."))
    trigger_max_innovation_m: float | None = Field(0.015, gt=0, le=1, description=(
        "Line 18 waits while the mean horizontal distance between the last 3 measurements and "
        "their predictions exceeds this (a turning or accelerating target, or a jumping "
        "measurement: the prediction 0.4 s ahead is poor then). None: the paper's."))
    trigger_check_period_s: float = Field(0.01, gt=0, le=1, description=(
        "Line 18 is also checked this often between perception frames (the TCP gets there "
        "later), and the pre-grasp moved to the new prediction."))
    perception_latency_s: float = Field(0.06, ge=0, le=2, description=(
        "Frame capture -> grasps ready in `eval catch`, at the least (a frame whose compute takes "
        "longer takes that): a camera frame period (33 ms) plus the learned perception's median "
        "on two cores (22 ms) and the transport. The paper's perception on a GPU: 0.1."))
    descend_time_s: float = Field(0.25, ge=0, le=1, description=(
        "Pre-grasp -> grasp as the arm moves it (measured): timed_close times the close to it; "
        "paper and intercept count it in the horizon (configs/paper.yaml and "
        "configs/intercept.yaml: 0.1, what they were tuned with)."))
    strategy: Literal["paper", "intercept", "timed_close"] = Field("timed_close", description=(
        "The moment of the catch. paper: line 18 fires on its thresholds and the jaws close "
        "from full opening. intercept: while servoing the jaws open only to the tracked "
        "grasp's width plus preshape_margin_m; line 18 also needs the chance that the jaws "
        "capture the target where it is predicted at contact (`control/strategy.py`) to be at "
        "least capture_fire_p, and the descent retreats to the pre-grasp without closing (an "
        "aborted attempt) when a new frame drops it below capture_abort_p. timed_close: the close "
        "is timed to the descent (jaws timed_close_margin_m wider than the grasp when the TCP "
        "gets down) and the TCP re-aims at the pre-grasp on every frame until it leaves."))
    timed_close_margin_m: float = Field(0.015, ge=0, le=0.085, description=(
        "timed_close: the opening beyond the tracked grasp's width when the TCP reaches the "
        "grasp (m), the close timed to the descent (descend_time_s) for it."))
    preshape_margin_m: float = Field(0.03, ge=0, le=0.085, description=(
        "intercept: the opening beyond the tracked grasp's width while servoing (m)."))
    capture_fire_p: float = Field(0.5, ge=0, le=1, description="intercept: line 18 needs this capture chance.")
    capture_abort_p: float = Field(0.2, ge=0, le=1, description="intercept: below it the descent retreats.")
    capture_sigma_along_m: float = Field(0.021, ge=0, le=0.2, description=(
        "intercept: the spread (1 sigma) of the predicted centre at contact along the body (m), "
        "as measured (`eval catch`: trigger_error.at_contact, p50 / 0.674). Measured, not the "
        "filter's covariance: its process noise is set for a quick response, not a true spread."))
    capture_sigma_across_m: float = Field(0.0105, ge=0, le=0.2, description="intercept: the same across the body (m).")
    capture_sigma_yaw_deg: float = Field(25.0, ge=0, le=90, description="intercept: the same for yaw (deg).")
    capture_middle_fraction: float = Field(0.5, ge=0, le=1, description=(
        "intercept: the pads must close on this middle fraction of the body (not its tail)."))
    body_length_m: float = Field(0.10, gt=0, le=1, description=(
        "intercept: a target's length until its cloud segment has shown both its ends (m)."))
    close_distance_m: float = Field(0.01, gt=0, le=0.1, description=(
        "paper, intercept: close once the TCP is this near the grasp: fingers closing on the way "
        "down land on the fish's back and push it away."))
    close_delay_s: float = Field(0.4, ge=0, le=1, description=(
        "paper, intercept: grasp entry -> close, at the latest."))
    grasp_extra_depth_m: float = Field(0.015, ge=0, le=0.05, description=(
        "The grasp goal (not the pre-grasp) this much further along the approach than the "
        "detected grasp's depth: the camera sees a fish's back (or the water above it), and "
        "at the detected depth the fingertips stopped level with its centre and pushed it "
        "off its top half. 0: the detected depth (the paper's; the oracle preset's, whose "
        "grasps are at the true centre)."))
    refine_while_grasping: bool = Field(False, description=(
        "Keep measuring the target while the TCP descends and the fingers close (the paper's). "
        "False: the prediction made when the descent starts stands (at line 18, or when a timed "
        "close's hover ends); a wrist camera that close sees only the object's far end, inside "
        "its minimum range."))
    lift_height_m: float = Field(0.15, gt=0.05, le=0.5, description="Above the water surface.")
    max_approach_tilt_deg: float = Field(30.0, gt=0, le=90, description="Grasps steeper are ignored.")
    nearest_max_jump_m: float = Field(0.06, gt=0, description="nearest: farther is a lost track.")
    nearest_rotation_weight_m: float = Field(0.1, ge=0, le=1, description=(
        "nearest: distance a half turn of orientation counts as (0: position alone)."))
    association: AssociationTrackerConfig = AssociationTrackerConfig()
    track_from_ready_m: float | None = Field(0.03, gt=0, le=1, description=(
        "After an attempt, a new track starts only on a frame captured once the TCP is back "
        "this near the ready (observation) pose: from lower, the wrist camera sees its own "
        "closed fingers and objects too near to see whole (a lost track starts anew at once). "
        "None: on any frame (the paper's)."))
    lost_after_s: float = Field(0.3, ge=0, le=2, description=(
        "A target unseen this long is lost (paper: 0, at once); meanwhile the prediction coasts."))
    empty_grasp_width_m: float = Field(0.004, ge=0, description="Closed narrower: nothing held.")
    # Camera grasps jitter by centimetres from frame to frame (which grasps of a body the
    # detector returns, their angle bins): smoothed harder than the oracle's exact poses.
    # Fish swim along their bodies (sideways speed ~0): both filters extrapolate along the
    # tracked axis. A camera's segment centre slides along the body, not across it, and its
    # speed is taken from the segment's seen ends (centres alone left it 1-2 cm/s slow).
    kalman: KalmanConfig = Field(KalmanConfig(position_noise_m=0.03, accel_noise=0.3, yaw_noise_rad=0.3,
                                              yaw_accel_noise=0.5, motion="along_axis",
                                              across_noise_m=0.005, speed_noise_mps=0.03), description=(
        "The Kalman predictor's filter (tuned for camera perception; configs/oracle.yaml has "
        "the oracle baseline's)."))
    imm: IMMConfig = IMMConfig()

    @model_validator(mode="before")
    @classmethod
    def _default_tracker(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("tracker") is None:
            perception = data.get("perception", cls.model_fields["perception"].default)
            data = {**data, "tracker": default_tracker(perception)}
        return data

    @model_validator(mode="after")
    def _tracker_needs_features(self) -> ControllerConfig:
        if self.tracker == "association" and self.perception != "learned":
            raise ValueError("tracker: association compares the learned module's feature "
                             f"vectors; it needs perception: learned (got {self.perception!r})")
        return self


# --- perception --------------------------------------------------------------------------------

class GripperGeometryConfig(_Section):
    """The 3-box gripper of labels, collision checks and drawings: the pads of the arm's
    gripper (robots/rizon4/rizon4.xml: 8 mm thick, 4.75 cm long, 2.2 cm tall); grasp frame:
    x approach, y closing, z height. Contacts further back than the pads reach hold nothing."""

    finger_width_m: float = Field(0.008, gt=0, le=0.05)
    finger_length_m: float = Field(0.0475, gt=0, le=0.2, description="Along the approach, back from the tips.")
    height_m: float = Field(0.022, gt=0, le=0.1, description="Finger extent along z.")
    max_width_m: float = Field(0.085, gt=0, le=0.2, description="Widest opening.")
    width_margin_m: float = Field(0.005, ge=0, le=0.03, description="Added each side of the contacts.")


class AnalyticDetectorConfig(_Section):
    """Antipodal grasps from a single-view cloud, scored by force closure on observed points."""

    seeds: int = Field(512, ge=1, le=4096, description="Surface points tried per frame.")
    angles: int = Field(8, ge=1, le=48, description="In-plane rotations about the approach.")
    depths_m: tuple[PositiveFloat, ...] = (0.015, 0.03)
    normal_neighbours: int = Field(12, ge=4, le=64)
    cluster_radius_m: float = Field(0.012, gt=0, le=0.1, description="Objects: points this close connect.")
    neighbours: int = Field(1024, ge=8, le=4096, description="Points within reach looked at around a seed (nearest first).")
    max_friction: float = Field(1.0, gt=0, le=2, description="mu above this fails force closure.")
    min_points: int = Field(4, ge=2, description="Observed points needed between the fingers.")
    contact_band_m: float = Field(0.004, ge=0, le=0.02, description=(
        "A contact's normal is the mean over points this close to its plane (0: the one point)."))
    top_k: int = Field(100, ge=1, le=1000, description="Grasps kept after NMS (paper: top 100).")
    outlier_radius_m: float = Field(0.012, ge=0, le=0.1, description=(
        "Voxels with too few others this close are dropped (flying pixels); 0 keeps all."))
    outlier_min_neighbours: int = Field(4, ge=1, le=100)


class LearnedDetectorConfig(_Section):
    """The learned geometry module (GSNet-shaped) at inference."""

    weights: str = Field("weights/geometry_v4.pt", description=(
        "Checkpoint; a relative path is looked up from the working folder, then the repository."))
    seeds: int = Field(512, ge=1, le=8192, description=(
        "Graspable points sampled by farthest point sampling (the paper: M = 1024, over a "
        "whole scene). A tank frame has ~1,000 points at 5 mm voxels, 850 of them graspable: "
        "512 seeds still cover it and halve the grasp head; configs/bin_picking.yaml keeps 1024."))
    objectness_thresh: float = Field(0.5, ge=0, le=1)
    graspness_thresh: float = Field(0.03, ge=0, le=1, description=(
        "Of the network's graspness (0..1); GSNet's 0.1 leaves a fish in water without a "
        "grasp in a third of the frames it is seen in."))
    min_score: float = Field(0.05, ge=0, le=1, description="Grasps scoring less are dropped.")
    stable_score: bool = Field(True, description=(
        "Rank by score x (1 - stable score) (the paper); False: by the score alone (ablation)."))
    top_k: int = Field(100, ge=1, le=1000, description="Grasps kept after NMS (paper: top 100).")
    shadow_check: bool = Field(False, description=(
        "With collision detection, also drop grasps with a finger behind an observed point "
        "(along the camera's ray) that is not between the pads: inside a neighbour the single "
        "view shows only the top of. For piles (on in configs/bin_picking.yaml)."))
    half_turn_average: bool = Field(False, description=(
        "Run the network a second time on the cloud turned half a turn about the optical axis "
        "and average the two passes' grasp scores, widths and stable scores (test-time "
        "augmentation; the seeds, views and association features stay the first pass's). One "
        "more network pass a frame; on in configs/bin_picking.yaml."))
    geometry_only: bool = Field(False, description=(
        "The network sees no colours, whatever the caller passes (it is trained with colours "
        "dropped); the association module's colour groups still read them. On in "
        "configs/bin_picking.yaml, where colours given cost grasps."))
    threads: int = Field(2, ge=1, le=64, description="torch CPU threads.")
    association_weights: str | None = Field("weights/association_v3.pt", description=(
        "The temporal association module's checkpoint: its feature vectors become each "
        "grasp's features (what `--tracker association` compares). None: seed features."))


def _one_or_more(v: Any) -> Any:
    return (v,) if isinstance(v, str) else v


# One data folder, or several trained as one set (their label templates must agree).
DataFolders = Annotated[tuple[str, ...], BeforeValidator(_one_or_more), Field(min_length=1)]


class TrainingRunConfig(_Section):
    """What every `train` recipe's run takes: how often it logs and checkpoints, its CPU
    threads and its seed."""

    checkpoint_every: int = Field(500, ge=1)
    log_every: int = Field(50, ge=1)
    threads: int = Field(2, ge=1, le=64)
    seed: int = 0


class GeometryRecipeConfig(TrainingRunConfig):
    """What `train geometry` and `train distill` share: the loop (`learned/train.py: fit`),
    the seeds a frame trains and the frame's turn and jitter."""

    out: str = Field("runs/geometry", description="Checkpoints and metrics.jsonl go here.")
    steps: int = Field(12000, ge=1, le=10_000_000)
    lr: float = Field(1e-3, gt=0, le=1, description="Adam; poly decay to 0 (GSNet: power 0.9).")
    poly_power: float = Field(0.9, ge=0, le=5)
    seeds: int = Field(256, ge=8, le=4096, description=(
        "Seeds per frame in training, graspable by the labels (or by the teacher)."))
    explore_view_p: float = Field(0.3, ge=0, le=1, description=(
        "Chance a seed's grasp head trains at a view drawn by the labels (or by the teacher's "
        "view scores), not at the best one."))
    rotate_deg: float = Field(180.0, ge=0, le=180, description="Cloud turned about the camera axis.")
    point_jitter_m: float = Field(0.001, ge=0, le=0.01)
    validation_frames: int = Field(24, ge=0, le=10000, description="Held back from training.")


class GeometryTrainConfig(GeometryRecipeConfig):
    """`dyngrasp train geometry`: the recipe (configs/geometry_cpu.yaml is the default)."""

    data: DataFolders = Field(..., description="`dyngrasp data generate` folder(s).")
    init: str | None = Field(None, description=(
        "Geometry weights to start from (fine-tuning on new data); None: from scratch."))
    color_jitter: float = Field(0.1, ge=0, le=1)
    repaint_p: float = Field(0.0, ge=0, le=1, description=(
        "Chance a frame's objects and background are each repainted a random colour (shading kept)."))
    exposure: tuple[PositiveFloat, PositiveFloat] = Field((1.0, 1.0), description=(
        "Range of a frame's random brightness gain."))
    color_dropout_p: float = Field(0.0, ge=0, le=1, description=(
        "Chance a frame trains with no colours (all zero, as when none are given)."))


class TeacherConfig(_Section):
    """One teacher of `dyngrasp train distill` and the views it teaches on."""

    weights: str | None = Field(..., description=(
        "Geometry weights of the teacher (frozen); None: the folder's own analytic labels "
        "teach, with `train geometry`'s losses (the folder must hold labels)."))
    data: str = Field(..., description=(
        "`dyngrasp data generate` folder: views (labels: false, or with labels) for a network "
        "teacher; labelled views for the labels."))
    colors: Literal["given", "none"] | None = Field(None, description=(
        "The teacher network reads the views' colours as rendered (given, the default), or none "
        "(its geometry only mode). Not for labels: they read no colours."))
    share: float = Field(1.0, gt=0, le=1000, description="Relative chance a step draws from this folder.")

    @model_validator(mode="after")
    def _labels_read_no_colours(self) -> TeacherConfig:
        if self.weights is None and self.colors is not None:
            raise ValueError("colors: a teacher without weights is its folder's labels, which read "
                             "no colours; leave colors out")
        return self


class DistillTrainConfig(GeometryRecipeConfig):
    """`dyngrasp train distill`: a geometry module (the student, reading no colours) trained
    on its teachers' outputs, or on labels (configs/geometry_v5.yaml, configs/geometry_v6a.yaml)."""

    init: str = Field(..., description="Geometry weights the student starts from.")
    teachers: tuple[TeacherConfig, ...] = Field(..., min_length=1)
    out: str = Field("runs/distill", description="Checkpoints and metrics.jsonl go here.")
    steps: int = Field(4000, ge=1, le=10_000_000)
    lr: float = Field(3e-4, gt=0, le=1, description="Adam; poly decay to 0 (a fine-tune's rate).")
    validation_frames: int = Field(16, ge=0, le=10000, description="Held back from each folder.")
    checkpoint_every: int = Field(250, ge=1)
    rank_weight: float = Field(1.0, ge=0, le=100, description=(
        "Weight of the ranking loss: the student's order of a view's seeds by their best grasp "
        "(score x (1 - stable), the detector's) against the teacher's, a KL divergence of the "
        "two softmaxes. 0: off."))
    rank_temperature: float = Field(0.05, gt=0, le=1, description="Of those softmaxes (score units).")


class AssociationTrainConfig(TrainingRunConfig):
    """`dyngrasp train association` (configs/association_cpu.yaml is the default): the
    geometry module frozen, the association network trained on its dense grasps."""

    data: DataFolders | None = Field(None, description=(
        "`dyngrasp data generate` folder(s): adjacent views of static scenes. None: fish only."))
    geometry_weights: str = Field("weights/geometry_v1.pt", description="The frozen geometry module.")
    fish_sequences: int = Field(60, ge=0, le=10000, description=(
        "Swimming-fish sequences (half of them crossing pairs), from their own seed stream."))
    fish_duration_s: float = Field(4.0, gt=0, le=120)
    fish_colors: Literal["own", "random"] = Field("own", description=(
        "Fish kinds in their own colours, or each sequence painting each kind a random colour "
        "(the same within the sequence), so the module learns to compare colours, not a palette."))
    out: str = Field("runs/association", description="Pairs cache, checkpoints, metrics.jsonl.")
    steps: int = Field(6000, ge=1, le=10_000_000)
    lr: float = Field(1e-3, gt=0, le=1, description="Adam; poly decay (paper).")
    poly_power: float = Field(0.9, ge=0, le=5)
    pairs_per_step: int = Field(4, ge=1, le=256, description="Cloud pairs per mini-batch (paper: 4).")
    max_grasps: int = Field(512, ge=8, le=4096, description="Grasps per cloud used per step (paper: M).")
    tau: float = Field(0.1, gt=0, le=10, description="Contrastive temperature (paper: 0.1).")
    sigma: float = Field(0.1, gt=0, description="Positives: grasp distance at most this (paper: 0.1).")
    w_max_m: float = Field(0.085, gt=0, le=0.5, description=(
        "d = dt / w_max + gamma dR / pi. The paper calls w_max the gripper's maximum width "
        "and also prints 0.01 m; ours is 0.085 m (0.01 leaves 1-4% of grasps any positive)."))
    gamma: float = Field(0.1, ge=0, le=10, description="Rotation weight of the distance (paper: 0.1).")
    remove_object_p: float = Field(0.2, ge=0, le=1, description="Objects dropped from a pair (paper: 0.2).")
    rotate_deg: float = Field(30.0, ge=0, le=180, description="Pair turned together about the camera axis.")
    translate_m: float = Field(0.05, ge=0, le=1, description="Pair moved together (m).")
    color_jitter: float = Field(0.1, ge=0, le=1)
    validation_pairs: int = Field(40, ge=0, le=100000, description="Held back (every k-th pair).")


class LabelConfig(_Section):
    """Analytic grasp labels of a mesh (GraspNet's recipe): points x views x angles x depths."""

    points: int = Field(1000, ge=1, le=20000, description="Surface points labelled per object.")
    views: int = Field(300, ge=1, le=2000, description="Approach views (Fibonacci sphere).")
    angles: int = Field(12, ge=1, le=48, description="In-plane rotations about the approach.")
    depths_m: tuple[PositiveFloat, ...] = (0.005, 0.01, 0.02, 0.03, 0.04)
    friction_grid: tuple[PositiveFloat, ...] = Field(
        (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
        description="mu values tried; score = 1.1 - the smallest that holds (GraspNet).")
    model_spacing_m: float = Field(0.003, gt=0, le=0.02, description="Contact model: surface samples this far apart.")
    neighbours: int = Field(512, ge=16, le=4096, description="Model points looked at around a label point.")
    min_points: int = Field(4, ge=1, description="Model points needed between the fingers.")


class DataConfig(_Section):
    """Synthetic training data for the learned geometry module (`dyngrasp data generate`)."""

    pool_objects: int = Field(48, ge=0, le=2000, description="Procedural training shapes, labelled once each.")
    mesh_objects: int = Field(0, ge=0, le=600, description=(
        "Meshes drawn from pybullet's random_urdfs training folders (000-599) into the pool, "
        "beside the procedural shapes (needs `pip install pybullet`)."))
    appearance: Literal["random", "palette"] = Field("random", description=(
        "Object, bin and table colours and light: drawn per scene, or the fixed palette "
        "(orange, blue, yellow on a green bin) of the first data sets."))
    scenes: int = Field(60, ge=1, le=100000)
    objects_per_scene: int = Field(8, ge=1, le=20)
    views_per_scene: int = Field(8, ge=2, le=64, description="Wrist-camera views, in adjacent pairs.")
    in_water_fraction: float = Field(0.25, ge=0, le=1, description="Scenes whose bin holds water.")
    surface_fraction: float = Field(0.0, ge=0, le=1, description=(
        "Scenes like the fish tank: water hides the bin floor, objects float with their tops "
        "out, and the crop keeps only what stands above the surface inside the walls (no "
        "background in the cloud at all, as in the tank's workspace crop)."))
    label_points: int = Field(256, ge=16, le=20000, description="Labelled surface points per shape.")
    labels: bool = Field(True, description=(
        "Label the grasps; False: views only (clouds, colours, seed region, which object each "
        "point is), for `dyngrasp train distill`, whose teachers give the targets: minutes, "
        "not the labels' hour."))
    range_m: tuple[PositiveFloat, PositiveFloat] = (0.25, 0.45)
    tilt_max_deg: float = Field(30.0, ge=0, le=60, description="Camera axis off straight down.")
    pair_step_m: float = Field(0.02, ge=0, le=0.2, description="Camera move between a pair's views.")
    seed: int = 0

    @model_validator(mode="after")
    def _some_objects(self) -> DataConfig:
        if self.pool_objects + self.mesh_objects == 0:
            raise ValueError("pool_objects + mesh_objects: the pool needs at least one object")
        return self


class BoxConfig(_Section):
    """Axis-aligned box in a frame that the field using it names (m)."""

    min_xyz: Vec3
    max_xyz: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> BoxConfig:
        if any(lo >= hi for lo, hi in zip(self.min_xyz, self.max_xyz)):
            raise ValueError("min_xyz must be below max_xyz on every axis")
        return self


# The gripper as the wrist camera sees it, in the TCP frame (rizon4.xml, 5 mm margin): the two
# pads from fully open to a 6 cm opening (a timed close still looks while they close, and
# intercept pre-shapes them) and the housing behind them. Points between them are the target.
GRIPPER_SELF_BOXES = (
    BoxConfig(min_xyz=(-0.016, 0.0225, -0.0525), max_xyz=(0.016, 0.0555, 0.005)),
    BoxConfig(min_xyz=(-0.016, -0.0555, -0.0525), max_xyz=(0.016, -0.0225, 0.005)),
    BoxConfig(min_xyz=(-0.040, -0.050, -0.145), max_xyz=(0.040, 0.050, -0.045)),
)


class PerceptionConfig(_Section):
    """From RGB-D to grasps: crop, voxels, detector, post-processing."""

    voxel_m: float = Field(0.005, gt=0, le=0.05, description="Paper: 5 mm.")
    max_pixels: int | None = Field(76_800, ge=1000, description=(
        "Frames with more pixels are read at a pixel stride so that at most this many are "
        "back-projected (76,800: 320x240); None reads every pixel."))
    # Workspace crop (xmin, xmax, ymin, ymax, zmin, zmax) in the robot base frame: the water of
    # the default tank, above its floor.
    lims_base: tuple[float, float, float, float, float, float] = (0.20, 0.66, -0.38, 0.38, -0.37, -0.10)
    approach_thresh_deg: float = Field(30.0, gt=0, le=180, description="Cone about straight down.")
    segment_link_m: float = Field(0.012, gt=0, le=0.1, description=(
        "Objects: cloud points this close belong to one segment, whose centre and long axis "
        "each grasp on it reports."))
    # The wrist camera sees the gripper's own fingers 0.07-0.11 m away; the target's top at the
    # pre-grasp pose is nearer than 0.11 m, so the gripper is cut out by its shape, not by depth.
    self_filter_tcp: tuple[BoxConfig, ...] = Field(GRIPPER_SELF_BOXES, description=(
        "Boxes in the TCP frame whose points are the robot itself."))
    gripper: GripperGeometryConfig = GripperGeometryConfig()
    analytic: AnalyticDetectorConfig = AnalyticDetectorConfig()
    learned: LearnedDetectorConfig = LearnedDetectorConfig()
    labels: LabelConfig = LabelConfig()


class AuthConfig(_Section):
    """Zenoh user/password authentication and the cell's access-control rules."""

    users_file: str | None = Field(None, description=(
        "'user:password' per line; every node and client must then authenticate. None: open."))
    operators: tuple[str, ...] = Field(("operator",), description="Users allowed to command and configure.")


class TlsConfig(_Section):
    """Certificates for `tls/...` endpoints (PEM files): every node listens with its own
    certificate and key; every session checks the others against the root CA."""

    root_ca_certificate: str | None = None
    certificate: str | None = Field(None, description="This host's certificate (nodes listen with it).")
    private_key: str | None = Field(None, description="Its private key.")


class CpuBudgetConfig(_Section):
    """Who gets the CPU first: the controller and the robot process, then perception."""

    realtime_priority: int | None = Field(20, ge=2, le=99, description=(
        "SCHED_FIFO priority for the controller and robot processes, where the OS permits it "
        "(root, CAP_SYS_NICE or an rtprio limit; else a message and the normal scheduler); the "
        "robot process's renderer runs 10 levels below its physics. None: not asked for."))
    control_nice: int = Field(-5, ge=-20, le=19, description=(
        "Niceness of the controller and robot processes (below 0 needs permission; refused: "
        "said, and left at 0)."))
    perception_nice: int = Field(-5, ge=-20, le=19, description=(
        "Niceness of the perception process. Below 0 it goes before the other jobs on the "
        "machine (at 0 a CPU hog beside the cell took half its frames), and stays below the "
        "controller and robot process while they run at real-time priority; without that, "
        "keep it above `control_nice`."))
    perception_batch: bool = Field(True, description=(
        "Perception under SCHED_BATCH: the kernel treats it as a CPU-bound batch job and lets "
        "the controller's wake-ups preempt it."))
    affinity: dict[Literal["control", "sim", "perceive"], list[int]] = Field(
        default_factory=lambda: {"control": [1], "sim": [0]}, description=(
            "CPUs each process may run on, by role; a role not named runs anywhere ({}: all "
            "anywhere). The default keeps the controller's and the robot process's wake-ups "
            "off each other's CPU and lets perception take what is left of both. A CPU the "
            "machine lacks is said and the process runs anywhere."))


class ServiceConfig(_Section):
    """The cell over Zenoh: endpoints, rates and the staleness limits of every input."""

    endpoint: str = Field("tcp/127.0.0.1:7447", pattern=r"^(tcp|udp|tls|quic)/.+:\d+$",
                          description="Where the rendezvous node listens; every other node and client connects here.")
    rendezvous: Literal["control", "robot"] = Field("control", description=(
        "The node that listens on `endpoint`: the controller daemon (reachable, and the cell's "
        "meeting point, while the robot process is down or restarting; the others reconnect "
        "when it comes back), or the robot process."))
    peers: tuple[str, ...] = Field((), description=(
        "More endpoints to connect to: other cells' robot processes, or routers, on one network."))
    camera: str = Field("wrist", pattern=r"^[A-Za-z0-9_\-]+$", description="Camera name in key expressions.")
    state_rate_hz: float = Field(500.0, ge=250, le=2000, description="Robot state publish rate.")
    command_stale_s: float = Field(0.05, gt=0, le=1, description="Robot holds when commands are older.")
    perception_stale_s: float = Field(0.2, gt=0, le=5, description="Controller stops approaching after.")
    robot_stale_s: float = Field(0.1, gt=0, le=5, description="Controller stops commanding after.")
    status_rate_hz: float = Field(5.0, ge=1, le=100, description="controller/status publish rate.")
    liveliness_lease_ms: int = Field(1000, ge=100, le=60000, description="Zenoh lease: how fast a dead node is seen.")
    gil_switch_interval_s: float = Field(0.0005, gt=0, le=0.05, description=(
        "Python's GIL hand-off interval in each node process (sys.setswitchinterval). At "
        "Python's 5 ms a busy thread keeps Zenoh's callbacks, and the states and commands "
        "they carry, waiting that long."))
    auth: AuthConfig = AuthConfig()
    tls: TlsConfig = TlsConfig()
    cpu: CpuBudgetConfig = CpuBudgetConfig()

    @model_validator(mode="after")
    def _tls_has_certificates(self):
        if self.endpoint.startswith("tls/") and self.tls.root_ca_certificate is None:
            raise ValueError("service.tls.root_ca_certificate: required for a tls/ endpoint")
        return self


class TaskConfig(_Section):
    """What the cell is for (base frame, m): target region, drop point, surface height.

    A real cell fills this in; the simulated cell's comes from `sim.tank` when it is left out."""

    target_region: BoxConfig = Field(..., description="Grasps outside this box are ignored.")
    drop_xyz: Vec3 = Field(..., description="Where the TCP releases a caught object (top-down).")
    surface_z: float = Field(..., description="Lifts go lift_height_m above this height.")

    @staticmethod
    def of_tank(tank: TankConfig) -> TaskConfig:
        """The simulated tank's task: its water volume less target_margin_m at the walls, up
        to 5 cm over the surface; the drop 25 cm over the surface above the bin."""
        (cx, cy), (sx, sy), m = tank.center_xy, tank.size_xy, tank.target_margin_m
        return TaskConfig(target_region=BoxConfig(min_xyz=(cx - sx / 2 + m, cy - sy / 2 + m, tank.floor_z),
                                                  max_xyz=(cx + sx / 2 - m, cy + sy / 2 - m, tank.water_z + 0.05)),
                          drop_xyz=(*tank.bin_center_xy, tank.water_z + 0.25), surface_z=tank.water_z)


class CellConfig(_Section):
    """One robot cell: robot, task, simulated world and motion stack."""

    name: str = Field("rizon4", pattern=r"^[A-Za-z0-9_\-]+$")
    robot: RobotConfig = RobotConfig()
    sim: SimConfig = SimConfig()
    driver: ArmDriverConfig = ArmDriverConfig()
    ik: IKConfig = IKConfig()
    servo: ServoConfig = ServoConfig()
    controller: ControllerConfig = ControllerConfig()
    perception: PerceptionConfig = PerceptionConfig()
    service: ServiceConfig = ServiceConfig()
    task: TaskConfig | None = Field(None, description=(
        "The cell's task region, drop point and surface; None: the simulated tank's (`sim.tank`)."))

    @model_validator(mode="before")
    @classmethod
    def _task_of_the_tank(cls, data: Any) -> Any:
        if not isinstance(data, dict) or data.get("task") is not None:
            return data
        try:
            tank = _field(_field(data, "sim", {}), "tank", {})
            tank = tank if isinstance(tank, TankConfig) else TankConfig.model_validate(tank)
        except ValidationError:
            return data   # the sim section's own errors are reported by its validation
        return {**data, "task": TaskConfig.of_tank(tank)}

    @model_validator(mode="before")
    @classmethod
    def _default_tracker(cls, data: Any) -> Any:
        # Learned perception tracks with association only when it has association weights.
        ctrl = _field(data, "controller", {})
        if not isinstance(ctrl, dict) or ctrl.get("tracker") is not None:
            return data
        learned = _field(_field(data, "perception", {}), "learned", {})
        weights = _field(learned, "association_weights",
                         LearnedDetectorConfig.model_fields["association_weights"].default)
        tracker = default_tracker(ctrl.get("perception", "learned"), weights is not None)
        return {**data, "controller": {**ctrl, "tracker": tracker}}

    @model_validator(mode="after")
    def _association_has_weights(self) -> CellConfig:
        if self.controller.tracker == "association" and not self.perception.learned.association_weights:
            raise ValueError("controller.tracker: association needs "
                             "perception.learned.association_weights (the feature vectors it compares)")
        return self


def _field(section: Any, name: str, default: Any) -> Any:
    """A field of a config section given either as a dict (raw input) or as a model."""
    if isinstance(section, dict):
        return section.get(name, default)
    return getattr(section, name, default)


def _format_errors(source: str, err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        field = ".".join(str(p) for p in e["loc"]) or "<root>"
        if e["type"] == "extra_forbidden":
            lines.append(f"{source}: {field}: unknown field")
        else:
            got = e.get("input")
            lines.append(f"{source}: {field}: {e['msg']} (got {got!r})")
    return "\n".join(lines)


def parse_config(data: dict[str, Any] | None, model: type[BaseModel] = CellConfig,
                 source: str = "<dict>") -> Any:
    """Validate a mapping into a typed config; errors name the source and the field."""
    try:
        return model.model_validate(data or {})
    except ValidationError as err:
        raise ConfigError(_format_errors(source, err)) from None


def load_config(path: str | Path | None = None, model: type[BaseModel] = CellConfig) -> Any:
    """Load a YAML file into a typed config (defaults when path is None)."""
    if path is None:
        return model()
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {err}") from None
    if data is not None and not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return parse_config(data, model, str(path))
