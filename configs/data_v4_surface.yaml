# The surface scenes of weights/geometry_v4.pt (model card weights/geometry_v4.md): the pool of
# configs/data_v3.yaml floating in deep water with their tops out, the cloud only what stands
# above the surface (the fish tank's case: a cloud with no background in it), random looks.
#   dyngrasp data generate --data-config configs/data_v4_surface.yaml --out ~/.cache/dyngrasp/data/surface_v4 --json
pool_objects: 24
mesh_objects: 40
appearance: random
surface_fraction: 1.0
scenes: 150
objects_per_scene: 6
views_per_scene: 8
seed: 4
