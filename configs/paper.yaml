# Algorithm 1 as the paper states it: every place where this project's controller departs from
# the paper, switched back. `dyngrasp eval catch --config configs/paper.yaml` measures the
# paper's loop on the same cell, seeds and perception as the defaults (docs/history.md has
# what each departure measured).
controller:
  strategy: paper                # line 18's thresholds alone, the jaws closing from full opening
  descend_time_s: 0.1            # the lead its horizon was tuned with (the arm takes 0.25 s)
  predictor: momentum            # the paper's 10-frame buffer
  approach_cone: 0.0             # the pre-grasp right above the prediction
  grasp_top_down: false          # the detected tilt, not levelled
  object_centre: false           # the tracked grasp where it lies, not its object's centre
  trigger_min_updates: 0         # line 18 from the first frame
  trigger_max_innovation_m: null # ... however poor the last predictions were
  grasp_extra_depth_m: 0.0       # the detected depth
  refine_while_grasping: true    # the target keeps being measured during the descent
  track_from_ready_m: null       # a new track on any frame
  lost_after_s: 0.0              # a target unseen once is lost
  association:
    gate: false                  # every grasp competes on similarity alone
