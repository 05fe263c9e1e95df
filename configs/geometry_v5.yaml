# weights/geometry_v5.pt (model card weights/geometry_v5.md), one of geometry_v6.pt's two ingredients:
# geometry_v4 taught, reading no colours, by geometry_v2 on procedural bins in its own palette
# (its procedural skill, which the mixed data of v3 and v4 diluted) and by geometry_v4 itself,
# geometry only, on random_urdfs meshes in random looks (so that the meshes keep v4's grasps):
#   dyngrasp data generate --data-config configs/data_v5_procedural.yaml --out ~/.cache/dyngrasp/data/distill_procedural --json
#   dyngrasp data generate --data-config configs/data_v5_meshes.yaml --out ~/.cache/dyngrasp/data/distill_meshes --json
#   dyngrasp train distill --config configs/geometry_v5.yaml --export weights/geometry_v5.pt
init: weights/geometry_v4.pt
teachers:
  - weights: weights/geometry_v2.pt
    data: ~/.cache/dyngrasp/data/distill_procedural
    colors: given
    share: 0.6
  - weights: weights/geometry_v4.pt
    data: ~/.cache/dyngrasp/data/distill_meshes
    colors: none
    share: 0.4
out: runs/geometry_v5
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
threads: 2
seed: 6
