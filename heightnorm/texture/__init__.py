"""Engine-ready textures: renormalised normal mipmaps, roughness mips, BC4/BC5 compression."""
