# The labelled ingredient of weights/geometry_v6.pt (model card weights/geometry_v6.md):
# geometry_v5's recipe from geometry_v4, with the analytic labels of 96 new procedural shapes as
# two more teachers (weights: null) drawn on a quarter of the steps. Then the soup of it and geometry_v5:
#   dyngrasp data generate --data-config configs/data_v5_procedural.yaml --out ~/.cache/dyngrasp/data/distill_procedural --json
#   dyngrasp data generate --data-config configs/data_v5_meshes.yaml --out ~/.cache/dyngrasp/data/distill_meshes --json
#   dyngrasp data generate --data-config configs/data_v6_labels.yaml --out ~/.cache/dyngrasp/data/labels_p61 --json
#   dyngrasp data generate --data-config configs/data_v6_labels.yaml --seed 62 --out ~/.cache/dyngrasp/data/labels_p62 --json
#   dyngrasp train distill --config configs/geometry_v6a.yaml --export runs/geometry_v6a.pt
#   dyngrasp train soup weights/geometry_v5.pt runs/geometry_v6a.pt --export weights/geometry_v6.pt
init: weights/geometry_v4.pt
teachers:
  - weights: weights/geometry_v2.pt
    data: ~/.cache/dyngrasp/data/distill_procedural
    colors: given
    share: 0.45
  - weights: weights/geometry_v4.pt
    data: ~/.cache/dyngrasp/data/distill_meshes
    colors: none
    share: 0.3
  - weights: null
    data: ~/.cache/dyngrasp/data/labels_p61
    share: 0.125
  - weights: null
    data: ~/.cache/dyngrasp/data/labels_p62
    share: 0.125
out: runs/geometry_v6a
steps: 3000
lr: 0.0003
poly_power: 0.9
seeds: 256
explore_view_p: 0.3
rank_weight: 0.5
rank_temperature: 0.05
rotate_deg: 180
point_jitter_m: 0.001
validation_frames: 16
checkpoint_every: 250
log_every: 50
threads: 1   # as it was trained, beside another run (2 gives the same recipe, faster alone)
seed: 6
