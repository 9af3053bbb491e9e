"""Numbers the host and the kernels must agree on, owned here and passed as ``-D`` defines."""

from __future__ import annotations

__all__ = ["EDGES"]

#: Edge name -> the kernels' EDGE_* value (kernels/common.h), for the normals and the blurs.
EDGES = {"wrap": 0, "clamp": 1, "mirror": 2}
