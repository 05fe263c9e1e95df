# The default simulated cell. Every field is optional: omitted fields take the paper's
# numbers or the ones measured here (see dyngrasp/config.py). Unknown or out-of-range fields are errors.
name: rizon4
robot:
  gripper:
    force_n: 20.0          # closing force limit (N)
    closing_time_s: 0.3    # open -> closed (s); the controller's prediction horizon includes it
  camera:
    width_px: 320
    height_px: 240
    rate_hz: 30.0
    min_range_m: 0.1       # L515-like: still sees the target at the pre-grasp pose
sim:
  timestep_s: 0.001
  fish:
    count: 8
    speed_scale: 1.0
    friction: 0.2
servo:
  rate_hz: 500.0
  stale_timeout_s: 0.1
service:
  endpoint: tcp/127.0.0.1:7447
  auth:
    # Every node and client authenticates; only `control` publishes robot commands and only
    # `control` and the operators may command or configure the controller (docs/service.md).
    # Remove this block (or set users_file: null) for an open cell.
    users_file: configs/users.example.txt
    operators: [operator]
