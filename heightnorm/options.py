"""Option values shared by several stages, and their one validation helper."""

from __future__ import annotations

__all__ = ["EDGES", "check_choice"]

#: Edge name -> the kernels' EDGE_* value (kernels/common.h), for the normals and the blurs.
EDGES = {"wrap": 0, "clamp": 1, "mirror": 2}


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``, else raise a ValueError naming ``name``.

    Examples
    --------
    >>> check_choice("edge", "wrap", tuple(EDGES))
    'wrap'
    """
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, not {value!r}")
    return value
