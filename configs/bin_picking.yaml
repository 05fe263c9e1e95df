# Picking from a pile with the learned detector (`dyngrasp eval grasps` loads it by default;
# `GraspDetector.from_preset("bin_picking")`): the bin-picking weights and two options the fish
# tank does without. Figures: weights/geometry_v6.md and docs/benchmarks.md.
perception:
  learned:
    weights: weights/geometry_v6.pt   # geometry only, for piles (weights/geometry_v6.md)
    association_weights: null         # the association module is the tank's, on its weights
    seeds: 1024                       # the paper's M: a pile has 10x a tank frame's points
    shadow_check: true        # no finger inside what the view shows only the top of
    half_turn_average: true   # a second network pass on the cloud turned half a turn
    geometry_only: true       # the weights never saw colours (weights/geometry_v6.md)
