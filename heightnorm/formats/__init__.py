"""File formats: images (OpenImageIO)."""
