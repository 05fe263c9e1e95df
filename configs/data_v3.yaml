# Training data of weights/geometry_v3.pt (model card weights/geometry_v3.md): procedural
# shapes and pybullet random_urdfs meshes (folders 000-599) in bins of random colours and light.
#   dyngrasp data generate --data-config configs/data_v3.yaml --out ~/.cache/dyngrasp/data/geometry_v3 --json
pool_objects: 24
mesh_objects: 40
appearance: random
scenes: 120
objects_per_scene: 8
views_per_scene: 8
seed: 4
