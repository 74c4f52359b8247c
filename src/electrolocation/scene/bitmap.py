"""Obstacles from a drawing: dark pixels are obstacle, light pixels water (§4.2.1).

The dissertation drew its complex environments as bitmaps and extracted the boundary points with
a MATLAB script. Here the image is read with Pillow, converted to grey levels, and the boundary
between dark and light is traced by marching squares (``contourpy``'s filled contours, which
return every outline with its holes). The traced outlines pass between pixel centres at the
threshold level, so grey anti-aliased drawings give sub-pixel boundaries; outlines are then
simplified (Douglas–Peucker, topology preserved) to drop the staircase of diagonal pixel edges.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from pathlib import Path

import contourpy
import numpy as np
import shapely
from shapely.geometry import Polygon

from .._validation import as_finite_array, check_nonnegative, check_positive
from ..errors import GeometryError, ParameterError
from ..materials import Material
from .obstacle import Obstacle

__all__ = ["MAX_BITMAP_PIXELS", "obstacles_from_bitmap", "read_bitmap"]

#: Largest drawing read, in pixels (rows × columns): 25 million, e.g. 5000 × 5000. At the
#: usual millimetre per pixel that is a 5 m square, far larger than any tank; the traced
#: outlines of a bigger drawing would take minutes and gigabytes. Pillow's own guard
#: (``DecompressionBombError``) is turned into the same error.
MAX_BITMAP_PIXELS = 25_000_000


def _too_large(what: object, rows: int | None, columns: int | None,
               detail: str = "") -> ParameterError:
    size = f"is {columns} × {rows} pixels" if rows is not None else "has too many pixels"
    note = f" (Pillow: {detail})" if detail else ""
    return ParameterError(
        "bitmap", what, f"{size}, more than the {MAX_BITMAP_PIXELS:,} pixels "
        "(MAX_BITMAP_PIXELS) a drawing may have; scale it down and raise 'scale' (m per "
        f"pixel) to match{note}")


def read_bitmap(path: str | Path) -> np.ndarray:
    """Grey levels of an image file in ``[0, 1]`` (0 black, 1 white), shape ``(rows, columns)``.

    Colour images are converted to luminance; transparent pixels count as white.

    Parameters
    ----------
    path : str or Path
        The image file (any format Pillow reads).

    Returns
    -------
    numpy.ndarray
        Grey levels, shape ``(rows, columns)``.

    Raises
    ------
    ParameterError
        If the file does not exist, Pillow cannot read it, or it has more than
        :data:`MAX_BITMAP_PIXELS` pixels.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    try:
        with warnings.catch_warnings():
            # Pillow warns (and past twice its limit raises) on huge images while reading
            # the header; the size is checked here against this package's own limit
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            image_file = Image.open(path)
        with image_file as image:
            columns, rows = image.size
            if rows * columns > MAX_BITMAP_PIXELS:
                raise _too_large(str(path), rows, columns)
            if image.mode in ("RGBA", "LA", "PA") or "transparency" in image.info:
                background = Image.new("RGBA", image.size, (255, 255, 255, 255))
                image = Image.alpha_composite(background, image.convert("RGBA"))
            grey = np.asarray(image.convert("L"), dtype=float) / 255.0
    except FileNotFoundError:
        raise ParameterError("bitmap", str(path), "no such file") from None
    except Image.DecompressionBombError as error:  # far past Pillow's own limit
        raise _too_large(str(path), None, None, detail=str(error)) from None
    except (UnidentifiedImageError, OSError) as error:
        raise ParameterError("bitmap", str(path), f"cannot be read as an image: {error}") from None
    return grey


def _polygons(darkness: np.ndarray, level: float, scale: float,
              origin: tuple[float, float]) -> list[Polygon]:
    rows, columns = darkness.shape
    padded = np.pad(darkness, 1)  # light border: every outline closes inside the image
    x = origin[0] + (np.arange(columns + 2) - 0.5) * scale
    y = origin[1] + (rows - np.arange(rows + 2) + 0.5) * scale  # row 0 is the top
    generator = contourpy.contour_generator(
        x, y, padded, fill_type=contourpy.FillType.OuterOffset, name="serial"
    )
    points, offsets = generator.filled(level, 2.0)
    shapes = []
    for xy, offset in zip(points, offsets, strict=True):
        rings = [xy[offset[i]:offset[i + 1]] for i in range(len(offset) - 1)]
        shape = shapely.make_valid(Polygon(rings[0], rings[1:]))
        shapes.extend(g for g in getattr(shape, "geoms", [shape]) if isinstance(g, Polygon))
    return shapes


def obstacles_from_bitmap(
    image: str | Path | np.ndarray,
    *,
    scale: float,
    material: Material,
    origin: Sequence[float] = (0.0, 0.0),
    threshold: float = 0.5,
    min_area: float | None = None,
    simplify: float | None = None,
    name: str = "bitmap",
    perfect_conductor: bool | None = None,
) -> tuple[Obstacle, ...]:
    """Trace the dark regions of a drawing into obstacles.

    Parameters
    ----------
    image : path or array_like, shape ``(rows, columns)``
        An image file (any format Pillow reads) or grey levels in ``[0, 1]`` (0 black).
    scale : float
        Metres per pixel.
    material : Material
        Material of every traced obstacle.
    origin : (float, float), default (0, 0)
        Position in metres of the image's lower-left corner; x grows to the right, y upwards.
    threshold : float, default 0.5
        Grey level below which a pixel is obstacle (``0 < threshold < 1``).
    min_area : float, optional
        Drop traced shapes smaller than this (m²); default four pixels.
    simplify : float, optional
        Douglas–Peucker tolerance in metres; default half a pixel. 0 keeps every traced point.
    name : str
        Obstacles are named ``"{name} 1"``, ``"{name} 2"`` … from left to right.
    perfect_conductor : bool, optional
        Passed to every :class:`Obstacle`.

    Returns
    -------
    tuple of Obstacle
        Possibly with holes (an outline drawn around water).

    Raises
    ------
    GeometryError
        If the image has no dark region.
    """
    if not isinstance(image, (str, Path)):
        shape = np.shape(image)
        if len(shape) == 2 and math.prod(shape) > MAX_BITMAP_PIXELS:
            raise _too_large(f"array of shape {shape}", shape[0], shape[1])
    grey = read_bitmap(image) if isinstance(image, (str, Path)) else as_finite_array(
        "image", image)
    if grey.ndim != 2 or min(grey.shape) < 2:
        raise ParameterError("image", grey.shape, "must be a 2D grey-level image of ≥ 2×2 pixels")
    if grey.min() < 0.0 or grey.max() > 1.0:
        raise ParameterError("image", (grey.min(), grey.max()), "grey levels must be in [0, 1]")
    scale = check_positive("scale", scale)
    threshold = check_positive("threshold", threshold)
    if threshold >= 1.0:
        raise ParameterError("threshold", threshold, "must be between 0 and 1")
    corner = as_finite_array("origin", origin)
    if corner.shape != (2,):
        raise ParameterError("origin", origin, "must be [x, y] in metres")
    min_area = 4 * scale * scale if min_area is None else check_nonnegative("min_area", min_area)
    tolerance = 0.5 * scale if simplify is None else check_nonnegative("simplify", simplify)
    shapes = _polygons(1.0 - grey, 1.0 - threshold, scale, (float(corner[0]), float(corner[1])))
    if tolerance > 0:
        shapes = [shapely.simplify(s, tolerance, preserve_topology=True) for s in shapes]
    shapes = [s for s in shapes if s.area >= min_area and s.area > 0]
    if not shapes:
        raise GeometryError(
            "image", f"{grey.shape[1]}×{grey.shape[0]} pixels",
            f"no dark region (grey level < {threshold:g}) of at least {min_area:.3g} m²",
        )
    shapes.sort(key=lambda s: (s.bounds[0], s.bounds[1]))
    return tuple(
        Obstacle(s, material, f"{name} {i + 1}", perfect_conductor=perfect_conductor)
        for i, s in enumerate(shapes)
    )
