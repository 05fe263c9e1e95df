# A second set of fish colours no data set here was drawn to match (near-black, white, violet):
# `dyngrasp eval catch --config configs/fish_unseen_colors_2.yaml ...`.
sim:
  fish:
    colors: [[0.08, 0.08, 0.1], [0.95, 0.95, 0.92], [0.5, 0.2, 0.8]]
