# The intercept strategy (`--strategy intercept`, docs/catching.md): laid over the config with
# it. It counts the descent in line 18's horizon with the 0.1 s it was measured with (the arm
# takes 0.25 s; the default self filter already reaches its pre-shaped fingers).
controller:
  strategy: intercept
  descend_time_s: 0.1
