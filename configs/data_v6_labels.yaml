# Labelled procedural bins for weights/geometry_v6.pt (model card weights/geometry_v6.md): 48 new
# training shapes a folder (seeds 61 and 62 draw their own from the training stream), six to a
# dry-ish bin, random looks (the student reads no colours). 17.5 min a folder on 2 cores, two
# run side by side:
#   dyngrasp data generate --data-config configs/data_v6_labels.yaml --out ~/.cache/dyngrasp/data/labels_p61 --json
#   dyngrasp data generate --data-config configs/data_v6_labels.yaml --seed 62 --out ~/.cache/dyngrasp/data/labels_p62 --json
pool_objects: 48
mesh_objects: 0
appearance: random
scenes: 100
objects_per_scene: 6
views_per_scene: 8
in_water_fraction: 0.1
seed: 61
