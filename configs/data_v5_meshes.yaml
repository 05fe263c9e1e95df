# Views without labels for weights/geometry_v5.pt (model card weights/geometry_v5.md): bins of
# four pybullet random_urdfs training meshes (folders 000-599) in random looks, where
# geometry_v4 (geometry only) is the teacher:
#   dyngrasp data generate --data-config configs/data_v5_meshes.yaml --out ~/.cache/dyngrasp/data/distill_meshes --json
pool_objects: 0
mesh_objects: 80
appearance: random
scenes: 200
objects_per_scene: 4
views_per_scene: 8
in_water_fraction: 0.1
labels: false
seed: 51
