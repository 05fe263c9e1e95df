"""The layout of one object row, as perception reports it per grasp and the wire carries it
(`Grasps.objects`, docs/wire-format.md). No dependencies: clients decode with it."""

# Its segment's centre xyz, its unit long axis (zeros: not elongated), the segment's reach back
# and forward along that axis from the centre (m, <= 0 and >= 0), and whether each of those
# ends is cut by the edge of view (1.0) or seen (0.0).
OBJECT_DIM = 10
AXIS, EXTENT, CUT = slice(3, 6), slice(6, 8), slice(8, 10)
