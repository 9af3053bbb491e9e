"""Run with a Python that has the bpy wheel: load an image file as Blender does (Non-Color)
and save its pixels, top row first, as a float32 (H, W, 4) .npy.

    python read_image.py IMAGE OUT.npy
"""

import sys

import bpy
import numpy as np

path, out = sys.argv[1], sys.argv[2]
image = bpy.data.images.load(path)
image.colorspace_settings.name = "Non-Color"
width, height = image.size
pixels = np.array(image.pixels[:], dtype=np.float32).reshape(height, width, 4)[::-1]
np.save(out, pixels)
print(width, height)
