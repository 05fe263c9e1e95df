# The bin-picking weights (weights/geometry_v2.pt, model card weights/geometry_v2.md):
# geometry_v1 fine-tuned on three more data sets of new training shapes and scenes, in two
# stages of 6,000 steps (the second adds the third data set):
#   dyngrasp data generate --scenes 80 --seed 1 --out ~/.cache/dyngrasp/data/geometry_s1 --json
#   dyngrasp data generate --scenes 120 --seed 2 --out ~/.cache/dyngrasp/data/geometry_s2 --json
#   dyngrasp data generate --scenes 120 --seed 3 --out ~/.cache/dyngrasp/data/geometry_s3 --json
#   dyngrasp train geometry --config configs/geometry_finetune.yaml --export runs/geometry_v2a.pt
#   dyngrasp train geometry --config configs/geometry_finetune.yaml --init runs/geometry_v2a.pt \
#       --data ~/.cache/dyngrasp/data/geometry_s1 ~/.cache/dyngrasp/data/geometry_s2 \
#              ~/.cache/dyngrasp/data/geometry_s3 --out runs/geometry_finetune_b \
#       --export weights/geometry_v2.pt
init: weights/geometry_v1.pt
data:
  - ~/.cache/dyngrasp/data/geometry_s1
  - ~/.cache/dyngrasp/data/geometry_s2
out: runs/geometry_finetune
steps: 6000
lr: 0.0003
poly_power: 0.9
seeds: 256
explore_view_p: 0.3
rotate_deg: 180
color_jitter: 0.1
point_jitter_m: 0.001
validation_frames: 24
checkpoint_every: 500
log_every: 50
threads: 2
seed: 1
