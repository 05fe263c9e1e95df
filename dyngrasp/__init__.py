"""dyngrasp: open, CPU-real-time dynamic grasping (AnyGrasp's spatial + temporal perception and
Algorithm 1), served over Zenoh and tested on a MuJoCo tank of robot fish."""

import os

# Offscreen GL rendering of the wrist camera where it exists, for the CLI and for scripts that
# import the package alike (the ray-cast fallback shades colour differently). MuJoCo reads it
# when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
