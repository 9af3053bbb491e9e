"""Test maps for the texture tests: fBm normal maps and analytic fields (float64 references)."""

import numpy as np

import heightnorm


def fbm_height(size, *, seed=0, slope=1.3):
    """Periodic fBm height in [0, 1]: random phases, amplitude |k|^-slope."""
    rng = np.random.default_rng(seed)
    k2 = np.fft.fftfreq(size)[:, None] ** 2 + np.fft.fftfreq(size)[None, :] ** 2
    k2[0, 0] = 1.0
    spectrum = (rng.normal(size=(size, size)) + 1j * rng.normal(size=(size, size))) \
        * k2 ** (-slope / 2)
    spectrum[0, 0] = 0
    h = np.fft.ifft2(spectrum).real
    return ((h - h.min()) / np.ptp(h)).astype(np.float32)


def fbm_normals(size, *, seed=0, tilt=9.0):
    """float32 unit normals of an fBm height with a median tilt near ``tilt`` degrees (the
    issue's measurements used 9)."""
    h = fbm_height(size, seed=seed)
    one = heightnorm.height_to_normal(h, strength=1.0)
    median = np.degrees(np.median(np.arccos(np.clip(one[..., 2], -1, 1))))
    return heightnorm.height_to_normal(h, strength=float(tilt / median))


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle_deg(a, b):
    a, b = unit(a), unit(b)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))
