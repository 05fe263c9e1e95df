"""The MuJoCo fish tank: scene, fish behaviour, wrist camera with noise, ground truth, success."""
