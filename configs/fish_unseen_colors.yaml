# The fish tank with its three kinds of fish in colours outside the first training palette
# (grey, green, pink): `dyngrasp eval catch --config configs/fish_unseen_colors.yaml ...`.
sim:
  fish:
    colors: [[0.5, 0.5, 0.5], [0.2, 0.65, 0.25], [1.0, 0.55, 0.75]]
