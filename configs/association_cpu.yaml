# The default recipe of the temporal association module: trains on 2 CPU cores.
# dyngrasp train association --config configs/association_cpu.yaml --export weights/association_v1.pt
data: ~/.cache/dyngrasp/data/geometry   # `dyngrasp data generate` output (static view pairs)
geometry_weights: weights/geometry_v1.pt
fish_sequences: 60
fish_duration_s: 4.0
out: runs/association_cpu
steps: 6000
lr: 0.001
poly_power: 0.9
pairs_per_step: 4
max_grasps: 512
tau: 0.1
sigma: 0.1
w_max_m: 0.085
gamma: 0.1
remove_object_p: 0.2
rotate_deg: 30
translate_m: 0.05
color_jitter: 0.1
validation_pairs: 40
log_every: 50
checkpoint_every: 500
threads: 2
seed: 0
