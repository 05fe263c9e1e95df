"""How a bin scene looks: object, bin and floor colours and the light's strength.

Training scenes and evaluations draw a random look per scene (domain randomisation), so that no
detector can learn that objects are orange, blue or yellow; `PALETTE` is the fixed look the
first weights were trained on, kept to reproduce their figures.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np

RGB = tuple[float, float, float]
# The fixed look of the first data sets: objects in turn orange, blue, yellow on a green bin.
PALETTE: tuple[RGB, ...] = ((0.8, 0.4, 0.2), (0.3, 0.5, 0.8), (0.8, 0.75, 0.3))
PALETTE_BIN: RGB = (0.35, 0.55, 0.35)
PALETTE_TABLE: RGB = (0.5, 0.5, 0.5)
APPEARANCE_STREAM = 9_000_001   # its own seed stream: the scene's physics draws stay the same
GREY_FRACTION = 0.25            # of random colours, this share is unsaturated (grey to black)
APPEARANCES = ("random", "palette")


@dataclass(frozen=True)
class Appearance:
    """Colours (rgb in [0, 1]) of each object, the bin and the table, and the light's diffuse
    strength (1 = the cell's usual light)."""

    objects: tuple[RGB, ...]
    bin: RGB = PALETTE_BIN
    table: RGB = PALETTE_TABLE
    light: float = 1.0

    @staticmethod
    def palette(count: int) -> Appearance:
        return Appearance(tuple(PALETTE[i % 3] for i in range(count)))

    @staticmethod
    def random(count: int, rng: np.random.Generator) -> Appearance:
        """Any hue, greys and near-blacks included; the light from dim to bright."""
        return Appearance(tuple(random_color(rng) for _ in range(count)),
                          random_color(rng), random_color(rng), float(rng.uniform(0.45, 1.3)))

    @staticmethod
    def make(kind: str, count: int, seed: int | list[int]) -> Appearance:
        """`kind` "palette" or "random" (drawn from `seed` in its own stream)."""
        if kind == "palette":
            return Appearance.palette(count)
        if kind == "random":
            seeds = seed if isinstance(seed, list) else [seed]
            return Appearance.random(count, np.random.default_rng([APPEARANCE_STREAM, *seeds]))
        raise ValueError(f"appearance {kind!r}: one of {APPEARANCES}")


def random_color(rng: np.random.Generator) -> RGB:
    sat = rng.uniform(0.0, 0.1) if rng.uniform() < GREY_FRACTION else rng.uniform(0.25, 1.0)
    r, g, b = colorsys.hsv_to_rgb(rng.uniform(), sat, rng.uniform(0.08, 1.0))
    return (round(r, 4), round(g, 4), round(b, 4))


def rgba(rgb: RGB) -> str:
    """MJCF's rgba attribute of an opaque colour."""
    return " ".join(f"{v:.4f}" for v in rgb) + " 1"
