"""The layout of one object row, as perception reports it per grasp and the wire carries it
(`Grasps.objects`, docs/wire-format.md). No dependencies: clients decode with it."""

# Its segment's centre xyz, its unit long axis (zeros: not elongated), the segment's reach back
# and forward along that axis from the centre (m, <= 0 and >= 0), and whether each of those
# ends is cut by the edge of view (1.0) or seen (0.0).
OBJECT_DIM = 10
AXIS, EXTENT, CUT = slice(3, 6), slice(6, 8), slice(8, 10)


class ObjectRow:
    """A typed view of one object row (any frame the row is in)."""

    __slots__ = ("row",)

    def __init__(self, row):
        self.row = row

    @property
    def centre(self):
        return self.row[:3]

    @property
    def axis(self):
        """Unit long axis (zeros: not elongated)."""
        return self.row[AXIS]

    @property
    def extent(self):
        """(back, forward) reach of the segment along the axis from the centre (m)."""
        lo, hi = self.row[EXTENT]
        return float(lo), float(hi)

    @property
    def cut(self):
        """(back, forward) ends cut by the edge of view: (False, False) when both are seen
        or the row has no such columns."""
        if len(self.row) < OBJECT_DIM:
            return False, False
        lo, hi = self.row[CUT]
        return bool(lo > 0.5), bool(hi > 0.5)

    @property
    def has_ends(self) -> bool:
        """Whether the row carries its extent and cut ends (a full OBJECT_DIM row)."""
        return len(self.row) >= OBJECT_DIM
