"""The preview's options: defaults, limits and :class:`PreviewSettings` (validated once)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..settings import CONVENTIONS
from ..validate import check_choice, check_real, check_rgb8, check_size, check_vector3

__all__ = ["DEFAULT_AMBIENT", "DEFAULT_BACKGROUND", "DEFAULT_LIGHT", "DEFAULT_SHININESS",
           "DEFAULT_SIZE", "DEFAULT_SPECULAR", "FLOAT_ENCODINGS", "MAX_FRAMES", "MAX_SIZE",
           "SHAPES", "PreviewSettings"]

SHAPES = ("quad", "sphere", "cube")
#: Float normal maps: "unit" components in [-1, 1] (height_to_normal, unpack_normals), or
#: "packed" (n + 1) / 2 in [0, 1] (normal_map(bits=32), float image files).
FLOAT_ENCODINGS = ("unit", "packed")
#: Toward the light, camera space: upper left, in front.
DEFAULT_LIGHT = (-0.5, 0.5, 1.0)
DEFAULT_AMBIENT = 0.08
DEFAULT_SPECULAR = 0.2
DEFAULT_SHININESS = 40.0
DEFAULT_BACKGROUND = (38, 40, 44)
DEFAULT_SIZE = (512, 512)
MAX_SIZE = 16384
MAX_FRAMES = 1000


@dataclass(frozen=True)
class PreviewSettings:
    """Validated options of one preview (see :func:`render_preview`)."""

    shape: str = "quad"
    light: tuple = DEFAULT_LIGHT
    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    size: tuple = DEFAULT_SIZE
    convention: str = "opengl"
    strength: float = 1.0
    ambient: float = DEFAULT_AMBIENT
    specular: float = DEFAULT_SPECULAR
    shininess: float = DEFAULT_SHININESS
    background: tuple = DEFAULT_BACKGROUND

    def __post_init__(self):
        check_choice("shape", self.shape, SHAPES)
        check_choice("convention", self.convention, CONVENTIONS)
        fix = object.__setattr__
        fix(self, "light", check_vector3("light", self.light))
        for name in ("yaw", "pitch", "roll"):
            fix(self, name, check_real(name, getattr(self, name), low=-1e6, high=1e6))
        fix(self, "size", check_size("size", self.size, maximum=MAX_SIZE))
        fix(self, "strength", check_real("strength", self.strength, low=-1e4, high=1e4))
        fix(self, "ambient", check_real("ambient", self.ambient, low=0.0, high=1.0))
        fix(self, "specular", check_real("specular", self.specular, low=0.0, high=1e3))
        fix(self, "shininess", check_real("shininess", self.shininess, low=0.0, high=1e4,
                                          low_open=True))
        fix(self, "background", check_rgb8("background", self.background))

    def world_matrix(self) -> np.ndarray:
        """Rotation: yaw about +y, then pitch about +x, then roll about +z (float64 3x3)."""
        y, p, r = (math.radians(a) for a in (self.yaw, self.pitch, self.roll))
        ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
        rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
        rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
        return rz @ rx @ ry


_OPTION_NAMES = ("shape", "light", "yaw", "pitch", "roll", "size", "convention", "strength",
                 "ambient", "specular", "shininess", "background")
