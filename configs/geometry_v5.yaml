# weights/geometry_v5.pt (model card weights/geometry_v5.md), the bin-picking preset's weights:
# geometry_v4 fine-tuned again with the bins drawn four times as often as the surface scenes
# (v4 drew frames alike, 55% of them surface scenes, and lost procedural bins to it):
#   (the data of configs/geometry_v4.yaml)
#   dyngrasp train geometry --config configs/geometry_v5.yaml --export weights/geometry_v5.pt
init: weights/geometry_v4.pt
data: [~/.cache/dyngrasp/data/geometry_v3, ~/.cache/dyngrasp/data/surface_v4]
data_weights: [0.8, 0.2]
out: runs/geometry_v5
steps: 2500
lr: 0.0002
poly_power: 0.9
seeds: 256
explore_view_p: 0.3
rotate_deg: 180
color_jitter: 0.1
repaint_p: 0.5
exposure: [0.6, 1.4]
color_dropout_p: 0.3
point_jitter_m: 0.001
validation_frames: 24
checkpoint_every: 250
log_every: 50
threads: 1
seed: 6
