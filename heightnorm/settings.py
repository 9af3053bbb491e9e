"""Settings of the conversion, one frozen dataclass per stage, grouped in :class:`MapSettings`.

Public functions take keyword options and build the settings once, at the boundary, with
:meth:`MapSettings.from_options`; everything below them (kernel launchers, the banded file path,
the dask blocks, the CLI) receives that object. Each stage validates its own fields in
``__post_init__`` (through :mod:`heightnorm.validate`), so a settings object that exists is valid.
:meth:`MapSettings.to_dict` and :meth:`MapSettings.from_dict` give plain JSON types, for
recording the settings in output metadata and reusing them.

Stages, in pipeline order: :class:`HeightSettings` (image -> height), :class:`DetailSettings`
(height -> filtered height), :class:`NormalSettings` (height -> normals), :class:`OutputSettings`
(normals -> stored map). Field names are unique across stages, so the flat keyword options of
:func:`heightnorm.normal_map` map one-to-one onto them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

from .cl.constants import EDGES, FILTERS
from .validate import check_bool, check_choice, check_real, check_sigma, check_weights

__all__ = ["ALPHA_MODES", "BITS", "CONVENTIONS", "DEFAULT_STRENGTH", "DETAIL_SIGMAS", "EDGES",
           "FILTERS", "MAX_SIGMA", "SOURCES", "DetailSettings", "HeightSettings", "MapSettings",
           "NormalSettings", "OutputSettings", "gaussian_radius"]

# -- height -------------------------------------------------------------------------------------

#: Accepted values of ``source``.
SOURCES = ("luminance", "average", "max", "min", "red", "green", "blue", "alpha")


@dataclass(frozen=True)
class HeightSettings:
    """How an image becomes a height (see :func:`heightnorm.height_from_image`)."""

    source: str = "luminance"
    srgb: bool = False
    invert: bool = False

    def __post_init__(self):
        check_choice("source", self.source, SOURCES)
        object.__setattr__(self, "srgb", bool(self.srgb))
        object.__setattr__(self, "invert", bool(self.invert))


# -- detail -------------------------------------------------------------------------------------

#: Gaussian sigmas (pixels) separating the four detail bands, finest first.
DETAIL_SIGMAS = (1.0, 2.0, 4.0, 8.0)
#: Largest accepted blur / flatten sigma in pixels (radius 4000).
MAX_SIGMA = 1000.0
#: Gaussian truncation in sigmas, as scipy.ndimage's default.
TRUNCATE = 4.0
#: Dequantize iterations as (dilation, count): taps 4 pixels apart first for the long ramps, then
#: 2 and 1 for the detail. 32 iterations in all.
DEQUANTIZE_SCHEDULE = ((4, 8), (2, 8), (1, 16))
#: Halo of the dequantize stage: each iteration reaches 2 * dilation pixels.
DEQUANTIZE_RADIUS = sum(2 * dil * count for dil, count in DEQUANTIZE_SCHEDULE)


@lru_cache(maxsize=64)
def gaussian_radius(sigma: float) -> int:
    """Half-width in pixels of the Gaussian of ``sigma``: ``int(4 * sigma + 0.5)`` (scipy's).

    Examples
    --------
    >>> from heightnorm.settings import gaussian_radius
    >>> gaussian_radius(1.0), gaussian_radius(2.5), gaussian_radius(0.1)
    (4, 10, 0)
    """
    return int(TRUNCATE * float(sigma) + 0.5)


@dataclass(frozen=True)
class DetailSettings:
    """Validated options of the detail stage (see the module docstring for the exact math).

    Parameters
    ----------
    blur : float
        Gaussian sigma in pixels applied to the height; 0 is off.
    detail : tuple of 4 floats or None
        Weights of the bands finest to largest; None or (1, 1, 1, 1) is off (stored as None).
    flatten : float or None
        Sigma of the blurred copy subtracted from the height; None or 0 is off (stored as None).
    dequantize : bool
        Smooth the quantisation staircase within half a level per pixel.

    Examples
    --------
    >>> from heightnorm.settings import DetailSettings
    >>> DetailSettings(blur=1.5, detail=(1, 1, 1, 1)).detail is None  # all ones: off
    True
    >>> DetailSettings(blur=2.0, flatten=16.0).radius  # halo: 8 + 64 pixels
    72
    """

    blur: float = 0.0
    detail: tuple[float, float, float, float] | None = None
    flatten: float | None = None
    dequantize: bool = False

    def __post_init__(self):
        object.__setattr__(self, "blur", check_sigma("blur", self.blur, maximum=MAX_SIGMA))
        flatten = check_sigma("flatten", self.flatten, maximum=MAX_SIGMA,
                              allow_none=True)
        object.__setattr__(self, "flatten", flatten or None)
        weights = self.detail
        if weights is not None:
            weights = check_weights("detail", weights, count=4)
            if weights == (1.0, 1.0, 1.0, 1.0):
                weights = None
        object.__setattr__(self, "detail", weights)
        object.__setattr__(self, "dequantize", check_bool("dequantize", self.dequantize))

    @property
    def active(self) -> bool:
        """False when every step is off (the height passes through untouched)."""
        return (self.dequantize or self.flatten is not None or gaussian_radius(self.blur) > 0
                or self.detail is not None)

    @property
    def band_terms(self) -> tuple[float, tuple[tuple[float, float], ...]]:
        """``(c, ((sigma, c_s), ...))``: ``h' = c h + sum c_s G_sigma(h)``, zero terms left out."""
        w0, w1, w2, w3 = self.detail if self.detail is not None else (1.0, 1.0, 1.0, 1.0)
        coeffs = (w1 - w0, w2 - w1, w3 - w2, 1.0 - w3)
        return w0, tuple((s, c) for s, c in zip(DETAIL_SIGMAS, coeffs, strict=True) if c != 0.0)

    @property
    def radius(self) -> int:
        """Pixels of halo the detail stage needs on each side (on top of the normals radius)."""
        r = DEQUANTIZE_RADIUS if self.dequantize else 0
        if self.flatten is not None:
            r += gaussian_radius(self.flatten)
        r += gaussian_radius(self.blur)
        if self.detail is not None:
            r += max((gaussian_radius(s) for s, _ in self.band_terms[1]), default=0)
        return r


# -- normals ------------------------------------------------------------------------------------

CONVENTIONS = ("opengl", "directx")
#: Default gain on the slope. An 8-bit photo texture's neighbouring pixels differ by a few levels,
#: slopes of ~0.01-0.03 per pixel; 8 tilts those by ~5-15 degrees, the look of the GIMP plugin's
#: Sobel at scale 1 (its effective gain is 8 in these units).
DEFAULT_STRENGTH = 8.0


@dataclass(frozen=True)
class NormalSettings:
    """Validated options of the normals stage; ``gains`` folds them into the kernel's kx, ky."""

    strength: float = DEFAULT_STRENGTH
    filter: str = "sobel3"
    edge: str = "wrap"
    convention: str = "opengl"
    invert_x: bool = False
    invert_y: bool = False

    def __post_init__(self):
        object.__setattr__(self, "strength", check_real("strength", self.strength, low=-1e6,
                                                        high=1e6))
        check_choice("filter", self.filter, tuple(FILTERS))
        check_choice("edge", self.edge, tuple(EDGES))
        check_choice("convention", self.convention, CONVENTIONS)

    @property
    def radius(self) -> int:
        return FILTERS[self.filter]

    @property
    def gains(self) -> tuple[float, float]:
        kx = -self.strength * (-1.0 if self.invert_x else 1.0)
        ky = self.strength * (1.0 if self.convention == "opengl" else -1.0)
        ky *= -1.0 if self.invert_y else 1.0
        return kx, ky


# -- output -------------------------------------------------------------------------------------

#: Accepted ``bits``: 8 and 16 store rounded integers, 32 float32.
BITS = (8, 16, 32)
#: ``alpha`` choices: RGB only, the input's alpha carried over, or the height stored in alpha.
ALPHA_MODES = ("none", "keep", "height")


@dataclass(frozen=True)
class OutputSettings:
    """How the normals are stored: ``bits`` per channel and what goes into alpha (files only)."""

    bits: int = 8
    alpha: str = "none"

    def __post_init__(self):
        if isinstance(self.bits, bool) or self.bits not in BITS:
            raise ValueError(f"bits must be 8, 16 or 32, not {self.bits!r}")
        object.__setattr__(self, "bits", int(self.bits))
        check_choice("alpha", self.alpha, ALPHA_MODES)


# -- all of them --------------------------------------------------------------------------------

_STAGES = (("height", HeightSettings), ("detail", DetailSettings), ("normals", NormalSettings),
           ("output", OutputSettings))


@lru_cache(maxsize=1)
def _owners() -> dict[str, str]:
    """Keyword option -> the stage whose field it is."""
    return {f.name: stage for stage, cls in _STAGES for f in dataclasses.fields(cls)}


def _json(value):
    return list(value) if isinstance(value, tuple) else value


@dataclass(frozen=True)
class MapSettings:
    """Every option of a conversion, one validated settings object per stage.

    Examples
    --------
    >>> from heightnorm.settings import MapSettings
    >>> s = MapSettings.from_options(strength=4, blur=1.5, bits=16)
    >>> s.normals.strength, s.detail.blur, s.output.bits, s.halo
    (4.0, 1.5, 16, 7)
    >>> MapSettings.from_dict(s.to_dict()) == s
    True
    """

    height: HeightSettings = HeightSettings()
    detail: DetailSettings = DetailSettings()
    normals: NormalSettings = NormalSettings()
    output: OutputSettings = OutputSettings()

    def __post_init__(self):
        for stage, cls in _STAGES:
            if not isinstance(getattr(self, stage), cls):
                raise TypeError(f"MapSettings.{stage} must be a {cls.__name__}, "
                                f"not {type(getattr(self, stage)).__name__}")

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """The keyword options :meth:`from_options` takes, in pipeline order."""
        return tuple(_owners())

    @classmethod
    def from_options(cls, **options) -> MapSettings:
        """Build and validate the settings from flat keyword options (``strength=``, ...).

        Options left out take their defaults; an unknown name raises TypeError.
        """
        owners = _owners()
        unknown = sorted(set(options) - set(owners))
        if unknown:
            raise TypeError(f"unknown option(s): {', '.join(unknown)} (accepted: "
                            f"{', '.join(owners)})")
        groups: dict[str, dict] = {stage: {} for stage, _ in _STAGES}
        for name, value in options.items():
            groups[owners[name]][name] = value
        return cls(**{stage: kind(**groups[stage]) for stage, kind in _STAGES})

    def options(self) -> dict:
        """The flat keyword options that :meth:`from_options` turns back into these settings."""
        return {name: value for stage, _ in _STAGES
                for name, value in dataclasses.asdict(getattr(self, stage)).items()}

    def replace(self, **options) -> MapSettings:
        """A copy with some keyword options changed (validated again)."""
        return MapSettings.from_options(**{**self.options(), **options})

    @property
    def halo(self) -> int:
        """Pixels of context each output pixel depends on (the normals' and detail radii)."""
        return self.normals.radius + self.detail.radius

    def to_dict(self) -> dict:
        """``{"height": {...}, "detail": {...}, "normals": {...}, "output": {...}}`` of plain
        JSON types (tuples as lists); :meth:`from_dict` reads it back."""
        return {stage: {k: _json(v) for k, v in dataclasses.asdict(getattr(self, stage)).items()}
                for stage, _ in _STAGES}

    @classmethod
    def from_dict(cls, data: dict) -> MapSettings:
        """The settings :meth:`to_dict` wrote (missing stages or fields take their defaults)."""
        if not isinstance(data, dict):
            raise TypeError(f"settings must be a dict of stages, not {type(data).__name__}")
        stages = dict(_STAGES)
        unknown = sorted(set(data) - set(stages))
        if unknown:
            raise ValueError(f"settings have unknown stage(s): {', '.join(unknown)} "
                             f"(accepted: {', '.join(stages)})")
        built = {}
        for stage, kind in _STAGES:
            fields = data.get(stage, {})
            if not isinstance(fields, dict):
                raise TypeError(f"settings[{stage!r}] must be a dict, not "
                                f"{type(fields).__name__}")
            names = {f.name for f in dataclasses.fields(kind)}
            extra = sorted(set(fields) - names)
            if extra:
                raise ValueError(f"settings[{stage!r}] has unknown field(s): {', '.join(extra)} "
                                 f"(accepted: {', '.join(sorted(names))})")
            if stage == "detail" and isinstance(fields.get("detail"), list):
                fields = {**fields, "detail": tuple(fields["detail"])}
            built[stage] = kind(**fields)
        return cls(**built)
