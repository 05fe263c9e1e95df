# A larger recipe (15x the steps, 4x the seeds) for a many-core machine; same data and network.
# (Training runs on the CPU; the numpy grouping between the parts keeps it there for now.)
data: ~/.cache/dyngrasp/data/geometry
out: runs/geometry_large
steps: 60000
lr: 0.001
poly_power: 0.9
seeds: 1024
explore_view_p: 0.3
rotate_deg: 180
color_jitter: 0.1
point_jitter_m: 0.001
validation_frames: 64
checkpoint_every: 2000
log_every: 100
threads: 16
seed: 0
