"""Juxtaposed cylinder pairs: the image of a pair against the sum of its members' images.

Two cylinders of equal radius side by side along x (:func:`pair_scene`), the sensor passing at
a fixed lateral distance with ``θ = 0``; :func:`pair_study` compares the image of the pair with
the sum of the two single-cylinder images (each solved alone), for a conductor–insulator pair
and for same-material pairs (:data:`PAIRS`), at several gaps (:data:`GAPS`), and reads both
through the conducting-tunnel estimator
(:func:`~electrolocation.jobs.studies.mixed.conducting_design_estimator`). It tests the text's claim
that a conductor and an insulator side by side give an image "smaller in magnitude and wider"
than either alone (§4.3.2.3, §5.5.2.3).

Part of the mixed-materials study (:mod:`electrolocation.jobs.studies.mixed`,
``docs/mixed-materials.md``). Lengths in metres, images in volts.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..._validation import as_finite_array, check_int_at_least, check_positive
from ...errors import GeometryError, ParameterError
from ...field.bem import BemModel
from ...geometry import Pose
from ...materials import Material
from ...scene.builders import circle
from ...scene.scene import Scene
from ...sensor import RingSensor
from ._common import (
    FREQUENCY,
    WATER,
    Progress,
    conducting_design_estimator,
    preset_material,
    progress_reporter,
)

__all__ = ["GAPS", "PAIRS", "QUICK_GAPS", "PairStudy", "pair_scene", "pair_study"]

#: Gaps (m) between the juxtaposed cylinders' surfaces in the full / quick study.
GAPS = (0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
QUICK_GAPS = (0.002, 0.02, 0.2)
#: Material pairs of the pair study (first cylinder at x < 0, second at x > 0).
PAIRS = (("aluminium", "pvc"), ("aluminium", "aluminium"), ("pvc", "pvc"))


def pair_scene(
    materials: Sequence[str | Material | None], *, gap: float, radius: float = 0.0375,
    lateral_distance: float = 0.08,
) -> Scene:
    """Two cylinders of ``radius`` at ``y = lateral_distance``, side by side along x.

    Their centres are at ``x = ∓(radius + gap/2)`` (first at x < 0); a ``None`` material leaves
    that cylinder out. Materials are :data:`~electrolocation.materials.PRESETS` names or
    :class:`Material`.

    Parameters
    ----------
    materials : sequence of (str, Material or None), length 2
        The first (x < 0) and second (x > 0) cylinder's material; None leaves it out.
    gap : float
        Gap between the cylinders' surfaces, m.
    radius : float, default 0.0375
        Cylinder radius, m.
    lateral_distance : float, default 0.08
        y of the cylinders' centres, m.

    Returns
    -------
    Scene
        The cylinders in water at the study's frequency.
    """
    gap = check_positive("gap", gap)
    radius = check_positive("radius", radius)
    lateral_distance = check_positive("lateral_distance", lateral_distance)
    if len(materials) != 2:
        raise ParameterError("materials", materials, "must name two materials (None: absent)")
    centre = radius + gap / 2
    obstacles = []
    for index, (item, x) in enumerate(zip(materials, (-centre, centre), strict=True)):
        if item is None:
            continue
        material = preset_material(f"materials[{index}]", item)
        obstacles.append(circle((x, lateral_distance), radius, material, material.name))
    names = "+".join("-" if m is None else preset_material("materials", m).name for m in materials)
    return Scene(tuple(obstacles), WATER, FREQUENCY, f"pair {names}, gap {gap:g} m")



def _peak_to_peak(images: np.ndarray) -> np.ndarray:
    """Largest peak-to-peak across the receptors along a pass: ``(..., P, m) -> (...)``."""
    return np.max(np.ptp(images, axis=-1), axis=-1)


def _half_width(x: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Full width (m) of the region where ``values`` exceed half their maximum.

    ``(..., P) -> (...)``, with linear interpolation at both ends.
    """
    values = np.asarray(values, dtype=float)
    flat = values.reshape(-1, values.shape[-1])
    widths = np.full(flat.shape[0], np.nan)
    for row, curve in enumerate(flat):
        peak = curve.max()
        if not peak > 0.0:
            continue
        above = np.flatnonzero(curve >= peak / 2)
        first, last = above[0], above[-1]
        left = x[first]
        if first > 0:
            a, b = curve[first - 1], curve[first]
            left = x[first - 1] + (peak / 2 - a) / (b - a) * (x[first] - x[first - 1])
        right = x[last]
        if last < len(x) - 1:
            a, b = curve[last], curve[last + 1]
            right = x[last] + (a - peak / 2) / (a - b) * (x[last + 1] - x[last])
        widths[row] = right - left
    return widths.reshape(values.shape[:-1])


@dataclass(frozen=True)
class PairStudy:
    """Images of juxtaposed cylinder pairs against the sum of their single images.

    Shapes: ``K`` material pairs (:data:`PAIRS`), ``G`` gaps, ``P`` poses along the pass,
    ``m`` receptors. The sensor passes along ``y = 0`` with ``θ = 0``; the cylinders' centres are
    at ``y = lateral_distance`` (on the sensor's left, so a conductor alone gives ``ŷ > 0``).

    Parameters
    ----------
    pairs : tuple of (str, str), length ``K``
        Material names of each pair (first at x < 0).
    gaps : ndarray, shape ``(G,)``
        Gaps between the cylinders' surfaces, m.
    x : ndarray, shape ``(P,)``
        Sensor x along the pass, m.
    radius : float
        Cylinder radius, m.
    lateral_distance : float
        y of the cylinders' centres, m.
    sensor_radius : float
        Ring radius of the sensor, m.
    panel_size : float
        Largest boundary panel of the BEM, m.
    pair_images : ndarray, shape ``(K, G, P, m)``
        Images of the pairs, V.
    single_images : ndarray, shape ``(K, G, 2, P, m)``
        Images of each member alone at its place, V.
    pair_estimate : ndarray, shape ``(K, G, P, 2)``
        ``(ŷ, θ̂)`` of the pairs' images (m, rad).
    single_estimate : ndarray, shape ``(K, G, 2, P, 2)``
        ``(ŷ, θ̂)`` of each member alone.
    superposed_estimate : ndarray, shape ``(K, G, P, 2)``
        ``(ŷ, θ̂)`` of the sum of the single images.
    seconds : float
        Wall time, s.
    """

    #: Material names of each pair (first at x < 0), length ``K``.
    pairs: tuple[tuple[str, str], ...]
    #: Gaps between the cylinders' surfaces, shape ``(G,)``, m.
    gaps: np.ndarray
    #: Sensor x along the pass, shape ``(P,)``, m.
    x: np.ndarray
    radius: float
    lateral_distance: float
    sensor_radius: float
    panel_size: float
    #: Images of the pairs, shape ``(K, G, P, m)``, V.
    pair_images: np.ndarray
    #: Images of each member alone at its place, shape ``(K, G, 2, P, m)``, V.
    single_images: np.ndarray
    #: ``(ŷ, θ̂)`` of the pairs' images, shape ``(K, G, P, 2)`` (m, rad).
    pair_estimate: np.ndarray
    #: ``(ŷ, θ̂)`` of each member alone, shape ``(K, G, 2, P, 2)``.
    single_estimate: np.ndarray
    #: ``(ŷ, θ̂)`` of the sum of the single images, shape ``(K, G, P, 2)``.
    superposed_estimate: np.ndarray
    #: Wall time, s.
    seconds: float

    @property
    def amplitude(self) -> np.ndarray:
        """Amplitude of the pair's image, ``(K, G)``, V.

        The largest peak-to-peak across the receptors at one pose of the pass.
        """
        return _peak_to_peak(self.pair_images)

    @property
    def single_amplitude(self) -> np.ndarray:
        """Amplitude (as :attr:`amplitude`) of each member's image alone, ``(K, G, 2)``, V."""
        return _peak_to_peak(self.single_images)

    @property
    def superposed_amplitude(self) -> np.ndarray:
        """Amplitude (as :attr:`amplitude`) of the sum of the single images, ``(K, G)``, V."""
        return _peak_to_peak(self.single_images.sum(axis=2))

    @property
    def superposition_error(self) -> np.ndarray:
        """``‖pair − (single₁ + single₂)‖ / ‖pair‖`` (Frobenius over the pass), ``(K, G)``."""
        difference = self.pair_images - self.single_images.sum(axis=2)
        return np.linalg.norm(difference, axis=(-2, -1)) / np.linalg.norm(
            self.pair_images, axis=(-2, -1))

    @property
    def peak_estimate(self) -> np.ndarray:
        """Largest ``ŷ`` along the pass for the pair, ``(K, G)``, m."""
        return self.pair_estimate[..., 0].max(axis=-1)

    @property
    def single_peak_estimate(self) -> np.ndarray:
        """Largest ``ŷ`` along the pass for each member alone, ``(K, G, 2)``, m."""
        return self.single_estimate[..., 0].max(axis=-1)

    @property
    def estimate_width(self) -> np.ndarray:
        """Full width at half maximum of ``ŷ(x)`` for the pair, ``(K, G)``, m."""
        return _half_width(self.x, self.pair_estimate[..., 0])

    @property
    def single_estimate_width(self) -> np.ndarray:
        """Full width at half maximum of ``ŷ(x)`` for each member alone, ``(K, G, 2)``, m."""
        return _half_width(self.x, self.single_estimate[..., 0])

    def index(self, first: str, second: str) -> int:
        """Position of the pair ``(first, second)`` in :attr:`pairs`.

        Parameters
        ----------
        first, second : str
            Material names of the pair's first (x < 0) and second cylinder.

        Returns
        -------
        int
            Index ``k`` along the study's first axis.

        Raises
        ------
        ParameterError
            If the pair is not in the study.
        """
        try:
            return self.pairs.index((first, second))
        except ValueError:
            raise ParameterError(
                "pair", (first, second), f"not in the study (pairs: {self.pairs})") from None


def pair_study(
    gaps: Sequence[float] = GAPS, *, pairs: Sequence[tuple[str, str]] = PAIRS,
    radius: float = 0.0375, lateral_distance: float = 0.08, sensor_radius: float = 0.0375,
    design_half_width: float = 0.115, reach: float = 0.4, poses: int = 41,
    panel_size: float = 0.0025, progress: bool | Progress | None = None,
) -> PairStudy:
    """Pass the sensor by juxtaposed cylinder pairs and by each cylinder alone (BEM, 2.5d).

    Parameters
    ----------
    gaps : sequence of float
        Gaps between the cylinders' surfaces (m, > 0).
    pairs : sequence of (str, str)
        Material names (:data:`~electrolocation.materials.PRESETS`) of the pairs.
    radius : float, default 0.0375
        Cylinder radius (m): the tank's 7.5 cm cylinders.
    lateral_distance : float, default 0.08
        Lateral distance (m) from the sensor's path to the cylinders' centres.
    sensor_radius : float, default 0.0375
        Ring radius of the sensor (m).
    design_half_width : float, default 0.115
        Half-width (m) of the conducting tunnel the estimator is designed on (the tank's).
    reach, poses : float, int
        The pass runs over ``x ∈ [−reach, reach]`` in ``poses`` equal steps.
    panel_size : float, default 0.0025
        Largest boundary panel (m); at most the closest receptor–cylinder distance.
    progress : bool or callable, optional
        As for :func:`~electrolocation.jobs.studies.offset.offset_sweep`.

    Raises
    ------
    GeometryError
        If the sensor disc would touch a cylinder.
    """
    gap_values = as_finite_array("gaps", gaps).reshape(-1)
    if gap_values.size == 0 or np.any(gap_values <= 0.0):
        raise ParameterError("gaps", gaps, "must be one or more positive gaps (m)")
    radius = check_positive("radius", radius)
    lateral_distance = check_positive("lateral_distance", lateral_distance)
    sensor = RingSensor(radius=check_positive("sensor_radius", sensor_radius))
    clearance = lateral_distance - radius - sensor.radius
    if clearance <= 0.0:
        raise GeometryError(
            "lateral_distance", lateral_distance,
            f"the sensor disc (radius {sensor.radius:g} m) would touch the cylinders (radius "
            f"{radius:g} m): need lateral_distance > {radius + sensor.radius:g} m",
        )
    panel_size = check_positive("panel_size", panel_size)
    if panel_size > clearance:
        raise ParameterError(
            "panel_size", panel_size,
            f"must be at most the receptors' closest distance to a cylinder ({clearance:g} m)",
        )
    pair_list = tuple((str(a), str(b)) for a, b in pairs)
    if not pair_list:
        raise ParameterError("pairs", pairs, "needs at least one pair of materials")
    for a, b in pair_list:
        preset_material("pairs", a), preset_material("pairs", b)
    count = check_int_at_least("poses", poses, 3)
    x = np.linspace(-check_positive("reach", reach), reach, count)
    report = progress_reporter(progress)
    start = time.perf_counter()
    estimator = conducting_design_estimator(sensor, design_half_width)

    # A cylinder alone at (x_c, d) seen from x is the one at (0, d) seen from x − x_c.
    centres = radius + gap_values / 2
    shifted = x[None, None, :] - np.array([-1.0, 1.0])[None, :, None] * centres[:, None, None]
    names = sorted({name for pair in pair_list for name in pair})
    alone = {}
    for name in names:
        model = BemModel(_alone_scene(name, radius, lateral_distance), panel_size=panel_size)
        zeros = np.zeros_like(shifted)
        alone[name] = model.image(sensor, Pose(shifted, zeros, zeros))  # (G, 2, P, m)
        report(f"pair study: {name} alone ({model.panels.count} panels)")
    single_images = np.array(
        [np.stack([alone[a][:, 0], alone[b][:, 1]], axis=1) for a, b in pair_list])
    pair_images = np.empty((len(pair_list), gap_values.size, count, sensor.receptors))
    zeros = np.zeros_like(x)
    for k, pair in enumerate(pair_list):
        for g, gap in enumerate(gap_values):
            scene = pair_scene(pair, gap=gap, radius=radius, lateral_distance=lateral_distance)
            model = BemModel(scene, panel_size=panel_size)
            pair_images[k, g] = model.image(sensor, Pose(x, zeros, zeros))
        report(f"pair study: {'+'.join(pair)} at {gap_values.size} gaps")
    return PairStudy(
        pairs=pair_list, gaps=gap_values, x=x, radius=radius,
        lateral_distance=lateral_distance, sensor_radius=sensor.radius, panel_size=panel_size,
        pair_images=pair_images, single_images=single_images,
        pair_estimate=estimator(pair_images), single_estimate=estimator(single_images),
        superposed_estimate=estimator(single_images.sum(axis=2)),
        seconds=time.perf_counter() - start,
    )


def _alone_scene(name: str, radius: float, lateral_distance: float) -> Scene:
    material = preset_material("pairs", name)
    return Scene((circle((0.0, lateral_distance), radius, material, name),), WATER, FREQUENCY,
                 f"{name} cylinder alone")
