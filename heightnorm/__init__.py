"""heightnorm: height maps and images to tangent-space normal maps, with OpenCL kernels.

Importing the package does no OpenCL work; the device is chosen and programs are built on first use.

Examples
--------
>>> import numpy as np, heightnorm
>>> height = np.random.default_rng(0).random((64, 64), dtype=np.float32)
>>> heightnorm.normal_map(height).shape
(64, 64, 3)
"""

from .cl.runtime import list_devices
from .errors import HeightnormError, KernelBuildError, OpenCLUnavailableError
from .formats.images import read_image, write_image
from .maps.detail import DETAIL_SIGMAS, DetailSettings, blur_height, filter_height
from .maps.height import SOURCES, height_from_image
from .maps.normals import (
    CONVENTIONS,
    DEFAULT_STRENGTH,
    EDGES,
    FILTERS,
    height_to_normal,
    normal_map,
)
from .maps.pack import pack_normals, unpack_normals
from .mesh.tangents import compute_tangents
from .preview.render import SHAPES, normal_map_with_preview, render_preview, render_preview_frames

__version__ = "0.1.0"

__all__ = [
    "CONVENTIONS", "DEFAULT_STRENGTH", "DETAIL_SIGMAS", "EDGES", "FILTERS", "SHAPES", "SOURCES",
    "DetailSettings", "HeightnormError", "KernelBuildError", "OpenCLUnavailableError",
    "__version__", "blur_height", "compute_tangents", "filter_height", "height_from_image",
    "height_to_normal", "list_devices", "normal_map", "normal_map_with_preview", "pack_normals",
    "read_image", "render_preview", "render_preview_frames", "unpack_normals", "write_image",
]
