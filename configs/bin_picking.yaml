# Picking from a pile with the learned detector (`dyngrasp eval grasps --config
# configs/bin_picking.yaml`): bin-picking weights and three options the fish tank does without.
# On 400 bins (seeds 0-19) the first grasp holds in 93.5% of bins against 80.0% with the
# defaults; each part and its cost are in docs/learned.md ("Picking from a pile"),
# weights/geometry_v2.md and docs/benchmarks.md.
perception:
  learned:
    weights: weights/geometry_v2.pt   # geometry_v1 fine-tuned on 320 more bin scenes
    association_weights: null         # association_v1 reads geometry_v1's features
    friction_check: true      # score x (1.1 - mu) on the observed points
    shadow_check: true        # no finger inside what the view shows only the top of
    half_turn_average: true   # a second network pass on the cloud turned half a turn
