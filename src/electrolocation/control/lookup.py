"""Build, and keep on disk, the nearest-image guard's lookup (:class:`ImageLookup`).

A lookup is simulated once per scale, material case and sensor: ``fields`` random fields
(:func:`~electrolocation.scene.generate.generate_scene`, seeds ``seed … seed + fields − 1``,
radii on the evaluation's 1 cm grid), each with ``poses`` poses drawn from the generator
seeded by the field's seed: ``x`` uniform over the course, ``y`` uniform between the
barricades, the heading normal about the course with ``heading_spread`` rad, keeping the poses
whose ring clears every obstacle by ``margin``. At each pose the superposed scene model
(:class:`~electrolocation.field.fast.superposed.SuperposedSceneModel`, the evaluation's) gives
the image, and shapely the signed distance from each point of the grid around the ring to the
nearest obstacle, clipped to ``clip``. The design seeds (1000 on) are not the evaluation's
(0 on), so a lookup has never seen the fields it is judged on.

Files are kept beside the fast scene models (:func:`~electrolocation.field.fast.cache
.cache_directory`) as ``guard-lookup-<key>.npz``, the key a SHA-256 of everything the lookup
depends on (the spec, the sensor, the scene-model settings, the format and package versions),
written to a temporary name and moved into place; a file of another key, or whose arrays do not
match their checksum, is rebuilt, never used.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from .._validation import check_choice, check_int_at_least, check_nonnegative, check_positive
from ..errors import ParameterError
from ..sensor import RingSensor
from .guard import EgocentricGrid, ImageLookup, image_features

__all__ = ["LOOKUP_FORMAT", "LookupSpec", "build_lookup", "cached_lookup", "load_lookup",
           "lookup_key", "save_lookup", "signed_distance"]

#: Version of the lookup file format (part of the key).
LOOKUP_FORMAT = 1


@dataclass(frozen=True)
class LookupSpec:
    """What a lookup is simulated from.

    Parameters
    ----------
    scale : {"1m", "tank"}
        The random fields' scale (:func:`~electrolocation.scene.generate.generate_scene`).
    materials : {"conductive", "insulating", "mixed"}
        Their material case.
    seed : int
        Seed of the first field.
    fields : int
        Number of fields.
    poses : int
        Poses per field.
    behind, ahead, side, spacing : float
        The grid around the ring (:meth:`EgocentricGrid.around`), m.
    clip : (float, float)
        The stored distances' range, m (beyond the arcs' reach a field is "far").

    The lengths' defaults are for the 7.5 cm ring of the 1 m scale (:meth:`scaled`).
    heading_spread : float
        Standard deviation of the poses' headings about the course, rad.
    margin : float
        Smallest clearance of a pose's ring, m.
    panel_size : float, optional
        Override of the scene model's largest boundary panel, m (default: the built-in field
        scenario's, as the evaluation; coarser is faster and less exact).
    """

    scale: str
    materials: str
    seed: int = 1000
    fields: int = 20
    poses: int = 1500
    behind: float = 0.10
    ahead: float = 0.35
    side: float = 0.25
    spacing: float = 0.025
    clip: tuple[float, float] = (-0.05, 0.30)
    heading_spread: float = 0.8
    margin: float = 0.002
    panel_size: float | None = None

    def __post_init__(self) -> None:
        from ..scene.generate import MATERIAL_CASES, SCALES

        check_choice("scale", self.scale, SCALES)
        check_choice("materials", self.materials, MATERIAL_CASES)
        object.__setattr__(self, "seed", check_int_at_least("seed", self.seed, 0))
        object.__setattr__(self, "fields", check_int_at_least("fields", self.fields, 1))
        object.__setattr__(self, "poses", check_int_at_least("poses", self.poses, 1))
        for name in ("behind", "heading_spread", "margin"):
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        for name in ("ahead", "side", "spacing"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        low, high = (float(v) for v in self.clip)
        if not (np.isfinite(low) and np.isfinite(high) and high > low):
            raise ParameterError("clip", self.clip, "must be (low, high) with high > low")
        object.__setattr__(self, "clip", (low, high))
        if self.panel_size is not None:
            object.__setattr__(self, "panel_size", check_positive("panel_size",
                                                                  self.panel_size))

    def scaled(self, factor: float) -> LookupSpec:
        """The same spec with every length (grid, clip, margin) times ``factor``.

        The defaults are stated for the 7.5 cm ring of the 1 m scale; the tank's 3.75 cm ring
        takes ``factor = 0.5``.

        Parameters
        ----------
        factor : float
            > 0.

        Returns
        -------
        LookupSpec
        """
        factor = check_positive("factor", factor)
        return dataclasses.replace(
            self, behind=self.behind * factor, ahead=self.ahead * factor,
            side=self.side * factor, spacing=self.spacing * factor,
            clip=(self.clip[0] * factor, self.clip[1] * factor), margin=self.margin * factor)

    @property
    def grid(self) -> EgocentricGrid:
        """The grid the fields are stored on."""
        return EgocentricGrid.around(behind=self.behind, ahead=self.ahead, side=self.side,
                                     spacing=self.spacing)


def signed_distance(geometry, points: np.ndarray) -> np.ndarray:
    """Distance from each point to ``geometry``, negative inside it, m.

    Parameters
    ----------
    geometry : shapely geometry
        The obstacles (their union).
    points : ndarray, shape ``(..., 2)``
        m.

    Returns
    -------
    ndarray, shape ``(...)``
    """
    import shapely

    points = np.asarray(points, dtype=float)
    x, y = points[..., 0].ravel(), points[..., 1].ravel()
    where = shapely.points(x, y)
    distance = shapely.distance(where, geometry)  # 0 inside
    inside = shapely.contains_xy(geometry, x, y)
    if inside.any():
        distance[inside] = -shapely.distance(where[inside], geometry.boundary)
    return distance.reshape(points.shape[:-1])


def _scene_settings(spec: LookupSpec) -> tuple[dict, tuple | None]:
    """The evaluation's scene-model settings: the built-in field scenario's environment."""
    from ..scenario import load_scenario

    name = f"{'tank-' if spec.scale == 'tank' else ''}field-conductive-wfi"
    env = load_scenario(name).environment
    panel = env.panel_size if spec.panel_size is None else spec.panel_size
    return {"dimension": env.dimension, "panel_size": panel, "depth": env.depth}, env.region


def build_lookup(spec: LookupSpec, sensor: RingSensor, reference_voltage: float, *,
                 on_field: Callable[[int], None] | None = None) -> ImageLookup:
    """Simulate a lookup (see the module docstring).

    Parameters
    ----------
    spec : LookupSpec
    sensor : RingSensor
        The ring the images are of.
    reference_voltage : float
        The features' ``V_ref``, V.
    on_field : callable, optional
        Called with each field's seed when it is done (a progress bar's update).

    Returns
    -------
    ImageLookup
    """
    import warnings

    import shapely
    from shapely.ops import unary_union

    from ..errors import AccuracyWarning
    from ..field.fast.superposed import SceneLibrary, SuperposedSceneModel
    from ..scene.generate import generate_scene

    grid = spec.grid
    cells = grid.points
    bem, region = _scene_settings(spec)
    library = None
    features, fields = [], []
    for seed in range(spec.seed, spec.seed + spec.fields):
        drawn = generate_scene("field", seed=seed, scale=spec.scale, materials=spec.materials,
                               radius_step=0.01)
        scene = drawn.scene()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)
            if library is None:
                library = SceneLibrary(sensor, bem, scene_size=scene.size,
                                       reach=2.0 * scene.size, region=region)
            model = SuperposedSceneModel.from_scene(scene, library)
        geometry = unary_union([obstacle.geometry for obstacle in scene.obstacles])
        shapely.prepare(geometry)
        rng = np.random.default_rng(seed)
        low, high = float(drawn.start_x), float(drawn.finish_x)
        half = float(drawn.half_width)
        poses: list[tuple[float, float, float]] = []
        while len(poses) < spec.poses:
            x, y = rng.uniform(low, high), rng.uniform(-half, half)
            heading = rng.normal(0.0, spec.heading_spread)
            if shapely.distance(shapely.points(x, y), geometry) > sensor.radius + spec.margin:
                poses.append((x, y, heading))
        pose = np.array(poses)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)
            images = np.asarray(model.image(sensor, pose))
        c, s = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
        world = np.stack([pose[:, 0:1] + c * cells[:, 0] - s * cells[:, 1],
                          pose[:, 1:2] + s * cells[:, 0] + c * cells[:, 1]], axis=-1)
        distance = np.clip(signed_distance(geometry, world), *spec.clip)
        features.append(image_features(images, reference_voltage))
        fields.append(distance.reshape(len(pose), *grid.shape))
        if on_field is not None:
            on_field(seed)
    return ImageLookup(np.concatenate(features), np.concatenate(fields), grid,
                       reference_voltage)


def lookup_key(spec: LookupSpec, sensor: RingSensor, reference_voltage: float) -> str:
    """The cache key of a lookup: 64 hexadecimal digits.

    Parameters
    ----------
    spec : LookupSpec
    sensor : RingSensor
    reference_voltage : float
        V.

    Returns
    -------
    str
    """
    bem, region = _scene_settings(spec)
    # the panel size enters as the one the scene model uses (in "bem"), given or not
    fields = {key: value for key, value in asdict(spec).items() if key != "panel_size"}
    document = {
        "format": LOOKUP_FORMAT, "version": __version__, "spec": fields,
        "sensor": [int(sensor.receptors), float(sensor.radius), float(sensor.current)],
        "reference_voltage": float(reference_voltage), "bem": bem,
        "region": None if region is None else [float(v) for v in region],
    }
    text = json.dumps(document, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def save_lookup(path: str | os.PathLike, key: str, lookup: ImageLookup,
                metadata: dict | None = None) -> Path:
    """Write a lookup atomically (temporary file, then ``os.replace``).

    Parameters
    ----------
    path : path-like
        Destination file; its directory is created.
    key : str
        The lookup's key (stored and checked on loading).
    lookup : ImageLookup
    metadata : dict, optional
        JSON-serialisable facts to keep with it (build time …).

    Returns
    -------
    pathlib.Path
    """
    from ..field.fast.cache import save_arrays

    arrays = {"features": lookup.features, "fields": lookup.fields, "x": lookup.grid.x,
              "y": lookup.grid.y, "reference_voltage": np.array(lookup.reference_voltage)}
    return save_arrays(path, {"key": key, "format": LOOKUP_FORMAT, **(metadata or {})}, arrays,
                       compressed=True)


def load_lookup(path: str | os.PathLike, key: str) -> ImageLookup | None:
    """Read a lookup, or ``None`` when the file is missing, unreadable, stale or corrupt.

    Parameters
    ----------
    path : path-like
    key : str
        The key it must have.

    Returns
    -------
    ImageLookup or None
    """
    from ..field.fast.cache import load_arrays

    found = load_arrays(path, key, LOOKUP_FORMAT)
    if found is None:
        return None
    _, arrays = found
    try:
        return ImageLookup(arrays["features"], arrays["fields"],
                           EgocentricGrid(arrays["x"], arrays["y"]),
                           float(arrays["reference_voltage"]))
    except (KeyError, ParameterError):  # arrays of another layout: a miss, rebuilt
        return None


def cached_lookup(spec: LookupSpec, sensor: RingSensor, reference_voltage: float, *,
                  cache_dir: str | os.PathLike | None = None,
                  on_build: Callable[[int], None] | None = None,
                  on_field: Callable[[int], None] | None = None) -> ImageLookup:
    """The lookup of ``spec`` from the cache, built and stored there if missing.

    Parameters
    ----------
    spec : LookupSpec
    sensor : RingSensor
    reference_voltage : float
        V.
    cache_dir : path-like, optional
        See :func:`~electrolocation.field.fast.cache.cache_directory`.
    on_build : callable, optional
        Called with the number of fields before a build (not when the cache has it): where a
        progress bar starts.
    on_field : callable, optional
        Progress callback of a build (:func:`build_lookup`).

    Returns
    -------
    ImageLookup
    """
    from ..field.fast.cache import cache_directory

    key = lookup_key(spec, sensor, reference_voltage)
    path = cache_directory(cache_dir) / f"guard-lookup-{key[:32]}.npz"
    found = load_lookup(path, key)
    if found is not None:
        return found
    if on_build is not None:
        on_build(spec.fields)
    start = time.perf_counter()
    lookup = build_lookup(spec, sensor, reference_voltage, on_field=on_field)
    save_lookup(path, key, lookup, {"build_s": round(time.perf_counter() - start, 1),
                                    "spec": asdict(spec)})
    return lookup
