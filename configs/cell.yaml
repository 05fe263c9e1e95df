# The default simulated cell. Every field is optional: omitted fields take the paper's
# numbers or the ones measured here (see dyngrasp/config.py). Unknown or out-of-range fields are errors.
name: rizon4
robot:
  gripper:
    force_n: 20.0          # closing force limit (N)
    speed_m_s: 0.15        # how fast the opening closes (m/s; 2F-85: 0.02-0.15); the controller's horizon counts the travel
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
