# The default recipe of the learned geometry module: trains on 2 CPU cores.
# dyngrasp train geometry --config configs/geometry_cpu.yaml --export weights/geometry_v1.pt
data: ~/.cache/dyngrasp/data/geometry   # `dyngrasp data generate` output
out: runs/geometry_cpu
steps: 7000
lr: 0.001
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
seed: 0
