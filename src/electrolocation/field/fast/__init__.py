"""Fast image models of fixed scenes: the direct BEM tabulated once, then interpolated.

User API: :func:`scene_model` (build or load from the cache) and :class:`FastSceneModel`.
Core: :mod:`.build` (what is tabulated and where, and why the ring's rotation is exact),
:mod:`.chebyshev` (interpolation on cells), :mod:`.tree` (cells and point location) and
:mod:`.cache` (keys, atomic files, the cache directory). ``docs/solver.md`` ("The fast scene
model") states the accuracy measured against the direct solver.
"""

from __future__ import annotations

import os
import time
import warnings

from ..._validation import check_choice
from ...errors import ParameterError
from ...materials import PERFECT_CONDUCTOR_CONTRAST
from ...scene.scene import Scene
from ...sensor import RingSensor
from .build import FastSettings, Table, build_table
from .cache import CACHE_ENV, cache_directory, cache_path, load_table, model_key, save_table
from .model import FALLBACKS, FastSceneModel

__all__ = [
    "CACHE_ENV",
    "FALLBACKS",
    "FastSceneModel",
    "FastSettings",
    "Table",
    "build_table",
    "cache_directory",
    "model_key",
    "scene_model",
]


def scene_model(
    scene: Scene, sensor: RingSensor | None = None, *, dimension: str = "2.5d",
    panel_size: float = 0.01, depth: float | None = None, sensor_depth: float | None = None,
    min_distance: float | None = None, k_step: float = 0.5,
    perfect_conductor_contrast: float = PERFECT_CONDUCTOR_CONTRAST,
    settings: FastSettings | None = None,
    bounds: tuple[float, float, float, float] | None = None, cache: bool = True,
    cache_dir: str | os.PathLike | None = None, rebuild: bool = False,
    fallback: str = "direct", missing: str = "build", progress: bool = False,
) -> FastSceneModel:
    """The fast model of a scene: loaded from the cache, or built (and cached).

    Parameters
    ----------
    scene : Scene
        The scene.
    sensor : RingSensor, optional
        Receptor count and ring radius to build for (default ``RingSensor()``); the model serves
        any current.
    dimension, panel_size, depth, sensor_depth, min_distance, k_step, perfect_conductor_contrast
        Settings of the direct :class:`~electrolocation.field.bem.BemModel` (ring electrodes)
        whose images are tabulated; same meaning and units (m) as there.
    settings : FastSettings, optional
        Tabulation settings (defaults: :class:`FastSettings`).
    bounds : tuple of float, optional
        ``(xmin, ymin, xmax, ymax)`` of the tabulated region, m; default the scene's bounds
        widened by ``settings.margin``.
    cache : bool, default True
        Look the table up in, and store it to, the cache.
    cache_dir : path-like, optional
        Cache directory (else ``$ELECTROLOCATION_CACHE``, else the user cache directory).
    rebuild : bool, default False
        Build even if a valid table is cached (and replace it).
    fallback : {"direct", "raise"}, default "direct"
        For poses the table does not resolve (see :class:`FastSceneModel`).
    missing : {"build", "direct"}, default "build"
        Without a valid cached table: build it (minutes for a large scene), or return the
        direct :class:`~electrolocation.field.bem.BemModel` with a warning that names the
        command that builds the table (what scenario runs do, so that a cold run costs what
        it did before).
    progress : bool, default False
        Show a progress bar while building.

    Returns
    -------
    FastSceneModel or BemModel
        The direct model only with ``missing="direct"`` and no cached table.
    """
    if not isinstance(scene, Scene):
        raise ParameterError("scene", scene, "must be a Scene")
    sensor = RingSensor() if sensor is None else sensor
    if not isinstance(sensor, RingSensor):
        raise ParameterError("sensor", sensor, "must be a RingSensor")
    settings = FastSettings() if settings is None else settings
    if not isinstance(settings, FastSettings):
        raise ParameterError("settings", settings, "must be a FastSettings")
    bem_settings = {
        "dimension": dimension, "panel_size": float(panel_size), "electrodes": "ring",
        "depth": depth, "sensor_depth": sensor_depth, "min_distance": min_distance,
        "k_step": float(k_step), "perfect_conductor_contrast": float(perfect_conductor_contrast),
    }
    key = model_key(scene, sensor, bem_settings, settings, bounds)
    path = cache_path(key, cache_dir)
    if cache and not rebuild:
        loaded = load_table(path, key)
        if loaded is not None:
            table, header = loaded
            return FastSceneModel(scene, sensor, table, bem_settings, fallback=fallback,
                                  key=key, build_seconds=float(header.get("build_seconds",
                                                                          float("nan"))),
                                  max_leaf_error=settings.tolerance)
    from ..bem import BemModel

    if check_choice("missing", missing, ("build", "direct")) == "direct":
        warnings.warn(
            f"no cached fast model of scene {scene.name!r} for these settings: using the direct "
            "BEM (one solve per image). Build the table once with `electrolocation scene build "
            f"{scene.name} --panel-size {panel_size:g} --sensor-radius {sensor.radius:g}"
            f"{'' if depth is None else f' --depth {depth:g}'}` (scenario roles: `--scenario "
            "NAME`) or scene_model(...)", UserWarning, stacklevel=2,
        )
        return BemModel(scene, **bem_settings)
    start = time.perf_counter()
    direct = BemModel(scene, **bem_settings)
    table = build_table(direct, sensor, settings, panel_size=panel_size, bounds=bounds,
                        progress=progress, bem_settings=bem_settings)
    seconds = time.perf_counter() - start
    if cache:
        save_table(path, key, table, {
            "scene": scene.name, "build_seconds": seconds, "solves": table.solves,
            "bem": bem_settings, "sensor": [sensor.receptors, sensor.radius],
        })
    return FastSceneModel(scene, sensor, table, bem_settings, fallback=fallback, direct=direct,
                          key=key, build_seconds=seconds, max_leaf_error=settings.tolerance)
