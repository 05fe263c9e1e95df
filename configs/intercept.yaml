# The intercept strategy (`--strategy intercept`, docs/catching.md): laid over the config with
# it. Pre-shaped fingers stand up to 1.5 cm further in than open ones; the self filter's finger
# boxes reach in that far, or the wrist camera sees its own fingers as objects near the target.
controller:
  strategy: intercept
perception:
  self_filter_tcp:
    - {min_xyz: [-0.016, 0.0225, -0.0525], max_xyz: [0.016, 0.0555, 0.005]}
    - {min_xyz: [-0.016, -0.0555, -0.0525], max_xyz: [0.016, -0.0225, 0.005]}
    - {min_xyz: [-0.040, -0.050, -0.145], max_xyz: [0.040, 0.050, -0.045]}
