# weights/geometry_v4.pt (model card weights/geometry_v4.md): geometry_v3 fine-tuned on its bins
# and on surface scenes (objects floating in deep water, the cloud only what stands out of it:
# the fish tank's case, where no background is left in the crop), colours repainted, brightened
# and dropped as for v3:
#   dyngrasp data generate --data-config configs/data_v3.yaml --out ~/.cache/dyngrasp/data/geometry_v3 --json
#   dyngrasp data generate --data-config configs/data_v4_surface.yaml --out ~/.cache/dyngrasp/data/surface_v4 --json
#   dyngrasp train geometry --config configs/geometry_v4.yaml --export weights/geometry_v4.pt
init: weights/geometry_v3.pt
data: [~/.cache/dyngrasp/data/geometry_v3, ~/.cache/dyngrasp/data/surface_v4]
out: runs/geometry_v4
steps: 4000
lr: 0.0003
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
threads: 2
seed: 5
