"""dyngrasp: open, CPU-real-time dynamic grasping (AnyGrasp's spatial + temporal perception and
Algorithm 1), served over Zenoh and tested on a MuJoCo tank of robot fish."""

__version__ = "0.1.0"
