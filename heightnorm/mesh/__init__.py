"""Meshes: preview shapes and tangent frames."""
