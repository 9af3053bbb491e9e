"""Baking a high-poly mesh's detail into a low-poly mesh's UV layout (normal, height, AO)."""

from .baker import BAKE_MAPS, BakeResult, bake

__all__ = ["BAKE_MAPS", "BakeResult", "bake"]
