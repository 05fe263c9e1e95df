# Views without labels for weights/geometry_v5.pt (model card weights/geometry_v5.md): dry-ish
# bins of six procedural training shapes in the first data sets' palette (orange, blue, yellow
# on a green bin), the look geometry_v2 was trained on and is the teacher for:
#   dyngrasp data generate --data-config configs/data_v5_procedural.yaml --out ~/.cache/dyngrasp/data/distill_procedural --json
pool_objects: 400
mesh_objects: 0
appearance: palette
scenes: 500
objects_per_scene: 6
views_per_scene: 8
in_water_fraction: 0.1
labels: false
seed: 50
