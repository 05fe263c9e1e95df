# The simulator-truth baseline (`--perception oracle`; an upper bound, never the product): laid
# over the cell's config whenever that perception is chosen. Truth poses are exact, so the
# filter trusts them (the camera filter smooths centimetres of jitter), and its grasps sit at
# the fish's true centre (no extra depth).
controller:
  perception: oracle
  grasp_extra_depth_m: 0.0
  kalman:
    # Constant acceleration: the oracle's pushes were fish changing speed as line 18 fired,
    # and a velocity state that lags them misses the contact (40 episodes of 8 fish: 310/333
    # caught against 309/339 with constant velocity, 20 pushes against 26; docs/history.md).
    model: ca
    motion: along_axis
    accel_noise: 5.0
    z_accel_noise: 0.3
    yaw_accel_noise: 6.0
    position_noise_m: 0.004
    across_noise_m: null
    yaw_noise_rad: 0.06
    gate_chi2: 16.3
    max_gated: 3
    speed_noise_mps: null
    speed_gate_chi2: 9.0
  # intercept's capture chance: the spread of the oracle's own predictions at contact
  # (eval catch --perception oracle, seeds 0-9, 8 fish: trigger_error.at_contact p50 / 0.674;
  # measured on 2026-12-22 with the constant-velocity filter, not re-read since)
  capture_sigma_along_m: 0.005
  capture_sigma_across_m: 0.005
  capture_sigma_yaw_deg: 10.0
