# weights/association_v3.pt (model card weights/association_v3.md): the association module
# trained on geometry_v4's features with association_v2's recipe: view pairs in random colours
# and fish sequences whose kinds are painted a random colour each (the same within a sequence),
# so it learns to compare colours, not to remember a palette.
#   dyngrasp train association --config configs/association_v3.yaml --export weights/association_v3.pt
data: ~/.cache/dyngrasp/data/geometry_v3
geometry_weights: weights/geometry_v4.pt
fish_sequences: 30
fish_duration_s: 4.0
fish_colors: random
out: runs/association_v3
steps: 3000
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
