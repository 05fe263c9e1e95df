"""Robot descriptions (MJCF) and robot-side drivers."""

from pathlib import Path

ROBOTS_DIR = Path(__file__).resolve().parent


def mjcf_path(relative: str = "rizon4/rizon4.xml") -> Path:
    """Absolute path of a robot description shipped in this package."""
    return ROBOTS_DIR / relative
