# weights/geometry_v3.pt (model card weights/geometry_v3.md): geometry_v2 fine-tuned on
# procedural shapes and random_urdfs meshes in random colours, with colour repainting, exposure
# and colour dropout so that objectness comes from geometry, not hue:
#   dyngrasp data generate --data-config configs/data_v3.yaml --out ~/.cache/dyngrasp/data/geometry_v3 --json
#   dyngrasp train geometry --config configs/geometry_v3.yaml --export weights/geometry_v3.pt
init: weights/geometry_v2.pt
data: ~/.cache/dyngrasp/data/geometry_v3
out: runs/geometry_v3
steps: 6000
lr: 0.0004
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
seed: 4
