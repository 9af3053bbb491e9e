"""Maps made from a height field: height from images, detail, normals, packing."""
