"""The boundary-element forward model: electric images of arbitrary scenes (user API).

:class:`BemModel` has the interface of the analytic models
(:class:`~electrolocation.field.base.FieldModel`): ``image(sensor, poses) -> (..., m)`` and
``clearance(poses, radius)``. Everything that depends only on the scene — the panels, one
system matrix per wavenumber and its LU factors — is computed once, when the model is built;
each batch of poses then costs, per wavenumber, one right-hand side per pose, one batched
triangular solve and the potentials at the receptors.

Images are complex for lossy or capacitive materials. :meth:`BemModel.complex_image` returns
Φ; :meth:`BemModel.image` returns the rig-measurable amplitude image, the in-phase part of Φ
relative to the nominal field's phase (the phase of ``1/γ_water``, ``docs/physics.md``), which is
Φ itself for real admittivities.
"""

from __future__ import annotations

import os
import time
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from threadpoolctl import threadpool_limits

from ..._validation import as_finite_array, check_choice, check_positive
from ...errors import AccuracyWarning, GeometryError, ParameterError
from ...geometry import Pose, as_pose
from ...scene.scene import Scene
from ...sensor import RingSensor
from ._kernels import nearest_panel
from .electrodes import check_electrodes, electrode_set
from .panels import PERFECT_CONDUCTOR_CONTRAST, Panels, discretise
from .quadrature import ModalRule, cosine_transform_rule, depth_rule, planar_rule
from .system import (
    PRECISIONS,
    ModalSystem,
    assemble,
    factorise,
    invert,
    perturbation,
    right_hand_side,
    single_layer_at,
)

__all__ = ["DIMENSIONS", "RESOLUTION", "THIN_INSULATOR", "BemModel", "in_phase"]

#: Valid ``dimension`` values.
DIMENSIONS = ("2.5d", "2d")
#: Smallest distance from an electrode or receptor to a boundary, in panel lengths, for which
#: images keep the accuracy stated in ``docs/solver.md`` (1 % of the image's peak-to-peak);
#: closer poses get an :class:`~electrolocation.errors.AccuracyWarning`.
RESOLUTION = 1.0
_INSULATING = 1e-3
#: Insulating bodies thinner than this many panel lengths get an AccuracyWarning.
THIN_INSULATOR = 3.0
#: Batches of fewer poses than this evaluate with single-threaded BLAS (see ``_evaluate``).
SERIAL_BLAS_BELOW = 64
#: Bytes of right-hand sides and densities, over all wavenumbers, one group of poses may hold
#: inside :meth:`BemModel.image` (see ``_accumulate``).
GROUP_BYTES = 128 * 2**20
#: Threads that share the wavenumbers' solves of a batch of few poses (each with serial BLAS).
SOLVE_THREADS = min(4, os.cpu_count() or 1)


def _solve_all(systems, rhs: list, threads: int) -> list:
    """Each system's solution of its right-hand sides, the wavenumbers shared by ``threads``."""
    n = systems[0].panels if systems else 0
    if threads <= 1 or len(systems) < 2:
        return [system.solve(r)[:, :n] for system, r in zip(systems, rhs, strict=True)]
    out: list = [None] * len(systems)

    def share(first: int) -> None:  # wavenumbers first, first + threads, …
        for i in range(first, len(systems), threads):
            out[i] = systems[i].solve(rhs[i])[:, :n]

    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(share, range(min(threads, len(systems)))))
    return out


def in_phase(image: np.ndarray, water_admittivity: complex) -> np.ndarray:
    """In-phase part of a complex image relative to the nominal phase ``arg(1/γ_water)``.

    ``Re(Φ · γ/|γ|)``, in volts, same shape as ``image``.

    Parameters
    ----------
    image : array_like of complex
        Complex electric image Φ, V (any shape).
    water_admittivity : complex
        Admittivity γ of the water at the working frequency, S/m.

    Returns
    -------
    ndarray of float
        The in-phase image, V, same shape as ``image``.
    """
    gamma = complex(water_admittivity)
    return np.real(np.asarray(image) * (gamma / abs(gamma)))


class BemModel:
    """Boundary-element electric images of a :class:`~electrolocation.scene.Scene`.

    Parameters
    ----------
    scene : Scene
        Obstacles, water and frequency.
    dimension : {"2.5d", "2d"}, default "2.5d"
        ``"2.5d"``: 3D point electrodes in the plane z = 0 and infinitely tall obstacles (the
        cosine transform of ``docs/physics.md``), or water of finite ``depth``. ``"2d"``: line
        electrodes (the planar problem a 2D finite-element model solves).
    panel_size : float, default 0.01
        Largest boundary panel in metres. Images are accurate to about 1 % of their
        peak-to-peak variation while every electrode and receptor is at least one panel length
        from a boundary (``docs/solver.md``).
    electrodes : {"ring", "monopole", "dipole"}, default "ring"
        Electrode model (:mod:`.electrodes`); ``"2d"`` refuses the blind ``"ring"``.
    dipole_length : float, optional
        Pole separation for ``"dipole"`` (m), default the ring radius.
    depth, sensor_depth : float, optional
        Finite water depth (m) with insulating surface and floor, and the electrodes' depth
        below the surface (default mid-depth). Only with ``"2.5d"``.
    min_distance : float, optional
        Closest approach (m) of an electrode or receptor to a boundary that the wavenumber rule
        must resolve; default ``panel_size``.
    k_step : float, default 0.5
        Step of the trapezoidal rule in ``ln k`` (:mod:`.quadrature`).
    scene_size : float, optional
        Size (m) that sets the smallest wavenumber of the 2.5d rule, default the scene's own.
        Models of parts of a larger scene pass the larger scene's size to share its rule (the
        fast scene model's isolated cylinders do).
    perfect_conductor_contrast : float, default 10⁶
        ``|κ|`` from which obstacles are perfect conductors (:mod:`.panels`).
    chunk : int, default 256
        Poses per batch inside :meth:`image` (bounds the memory of right-hand sides).
    precision : {"double", "single"}, default "double"
        Of the systems' inverses: ``"single"`` halves their memory and the time of an image of
        a few poses, moving images by about 10⁻⁷ of their size
        (:func:`~electrolocation.field.bem.system.invert`); the fast scene model's fallback
        uses it. The reference is ``"double"``.
    """

    def __init__(
        self, scene: Scene, *, dimension: str = "2.5d", panel_size: float = 0.01,
        electrodes: str = "ring", dipole_length: float | None = None,
        depth: float | None = None, sensor_depth: float | None = None,
        min_distance: float | None = None, k_step: float = 0.5,
        scene_size: float | None = None,
        perfect_conductor_contrast: float = PERFECT_CONDUCTOR_CONTRAST, chunk: int = 256,
        precision: str = "double",
    ) -> None:
        if not isinstance(scene, Scene):
            raise ParameterError("scene", scene, "must be a Scene")
        self._scene = scene
        self._dimension = check_choice("dimension", dimension, DIMENSIONS)
        self._electrodes = check_electrodes(electrodes, dimension)
        self._dipole_length = dipole_length
        self._panel_size = check_positive("panel_size", panel_size)
        self._chunk = max(1, int(chunk))
        self._precision = check_choice("precision", precision, PRECISIONS)
        distance = panel_size if min_distance is None else check_positive(
            "min_distance", min_distance)
        self._panels = discretise(scene, panel_size, perfect_conductor_contrast)
        size = scene.size if scene_size is None else check_positive("scene_size", scene_size)
        self._rule = self._make_rule(depth, sensor_depth, distance, k_step, size)
        self._check_posed()
        self._warn_thin_insulators()
        if self._panels.count == 0:
            warnings.warn(
                f"scene {scene.name!r} has no obstacles that differ from the water: every "
                "electric image is zero", UserWarning, stacklevel=2,
            )
        start = time.perf_counter()
        # every matrix assembled (numba's threads), then every one inverted in place (BLAS's):
        # alternating per wavenumber, each runtime's spinning threads slow the other's
        # (see _accumulate); the matrices take the memory the inverses keep
        matrices = [assemble(self._panels, k) for k in self._rule.wavenumbers] \
            if self._panels.count else []
        self._systems: tuple[ModalSystem, ...] = tuple(
            invert(matrices.pop(0), k, self._panels.count, self._precision)
            for k in self._rule.wavenumbers
        ) if self._panels.count else ()
        self._setup_seconds = time.perf_counter() - start

    def _make_rule(self, depth, sensor_depth, distance, k_step, size) -> ModalRule:
        if self._dimension == "2d":
            for name, value in (("depth", depth), ("sensor_depth", sensor_depth)):
                if value is not None:
                    raise ParameterError(name, value, "only for dimension='2.5d'")
            return planar_rule()
        if depth is not None:
            depth = check_positive("depth", depth)
            z = depth / 2 if sensor_depth is None else sensor_depth
            return depth_rule(depth=depth, sensor_depth=z, min_distance=distance)
        if sensor_depth is not None:
            raise ParameterError("sensor_depth", sensor_depth, "needs a finite depth")
        return cosine_transform_rule(min_distance=distance,
                                     scene_size=max(size, 0.5), step=k_step)

    def _check_posed(self) -> None:
        insulating = [b for b in self._panels.bodies
                      if b.enclosure and b.kind == "dielectric" and abs(b.contrast) < _INSULATING]
        if not insulating:
            return
        label = insulating[0].label
        if self._rule.wavenumbers[0] == 0.0:
            raise ParameterError(
                "dimension", self._dimension if self._rule.kind == "2d" else "finite depth",
                f"the insulating enclosure {label} isolates the water inside it in the 2D "
                "(k = 0) problem: its potential is then defined only up to a constant. Use "
                "dimension='2.5d' with infinite depth",
            )
        if self._electrodes == "monopole":
            raise ParameterError(
                "electrodes", "monopole", f"a source with a remote return cannot drive current "
                f"out of the insulating enclosure {label}; use 'ring' or 'dipole'",
            )

    def _warn_thin_insulators(self) -> None:
        """Thin insulators need panels finer than their thickness (docs/solver.md)."""
        for body in self._panels.bodies:
            thickness = 2 * body.geometry.area / body.geometry.length  # a strip's thickness
            size = body.panel_size or self._panel_size
            if body.kind == "dielectric" and abs(body.contrast) < 0.1 and (
                    thickness < THIN_INSULATOR * size):
                warnings.warn(
                    f"insulating obstacle {body.label} is about {1e3 * thickness:.3g} mm thick, "
                    f"less than {THIN_INSULATOR:g} panels of {1e3 * size:.3g} mm: the "
                    "single-layer formulation can be inaccurate for thin insulators (3–5 % of "
                    "the image of a 1.2 cm board at 5 mm panels, docs/solver.md); use "
                    f"panel_size ≤ {1e3 * thickness / THIN_INSULATOR:.2g} mm",
                    AccuracyWarning, stacklevel=3,
                )

    # -- properties -----------------------------------------------------------------------

    @property
    def scene(self) -> Scene:
        """The scene."""
        return self._scene

    @property
    def dimension(self) -> str:
        """``"2.5d"`` or ``"2d"``."""
        return self._dimension

    @property
    def electrodes(self) -> str:
        """The electrode model."""
        return self._electrodes

    @property
    def panels(self) -> Panels:
        """The boundary discretisation."""
        return self._panels

    @property
    def rule(self) -> ModalRule:
        """The wavenumber rule."""
        return self._rule

    @property
    def precision(self) -> str:
        """``"double"`` or ``"single"``: of the systems' inverses (see the constructor)."""
        return self._precision

    @property
    def setup_seconds(self) -> float:
        """Wall time spent assembling and factorising, seconds."""
        return self._setup_seconds

    @property
    def nbytes(self) -> int:
        """Memory held by the systems (inverses, or single-precision LU factors), bytes."""
        return sum(s.nbytes for s in self._systems)

    @property
    def water_admittivity(self) -> complex:
        """γ of the water at the scene's frequency, S/m."""
        return self._scene.water_admittivity

    # -- images ---------------------------------------------------------------------------

    def complex_image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Complex electric image Φ in volts, shape ``(..., m)``.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout, currents and disc radius).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).

        Returns
        -------
        ndarray of complex, shape ``(..., m)``
            Complex electric image at the ``m`` receptors, V.

        Raises
        ------
        GeometryError
            If the sensor disc (radius ``sensor.radius``) overlaps or touches an obstacle.

        Warns
        -----
        AccuracyWarning
            If an electrode or receptor is closer to a boundary than :data:`RESOLUTION` panel
            lengths, or than the wavenumber rule's ``min_distance``.
        """
        if not isinstance(sensor, RingSensor):
            raise ParameterError("sensor", sensor, "must be a RingSensor")
        pose = as_pose(poses)
        flat = pose.reshape(-1)
        self._check_clearance(sensor, flat)
        sources, currents = electrode_set(sensor, flat, self._electrodes, self._dipole_length)
        receptors = np.ascontiguousarray(sensor.receptor_positions(flat))
        self._warn_accuracy(np.concatenate([receptors, sources], axis=1), flat, sensor)
        centres = np.ascontiguousarray(np.stack([flat.x, flat.y], axis=-1))
        scale = max(sensor.radius, float(np.max(np.hypot(*(sources - centres[:, None, :]).T))))
        image = self._evaluate(sources, currents, receptors, centres, scale * (1 + 1e-12))
        return image.reshape(*pose.shape, sensor.receptors)

    def image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Amplitude (in-phase) electric image in volts, shape ``(..., m)``.

        See :meth:`complex_image` for errors and warnings.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout, currents and disc radius).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., m)``
            In-phase part of Φ relative to ``arg(1/γ_water)`` (:func:`in_phase`), V.
        """
        return in_phase(self.complex_image(sensor, poses), self.water_admittivity)

    def clearance(self, poses: Pose | object, radius: float) -> np.ndarray:
        """Gap in metres between a disc of ``radius`` and the nearest obstacle, ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad); only the centre ``(x, y)`` enters.
        radius : float
            Disc radius, m (≥ 0).

        Returns
        -------
        ndarray, shape ``(...)``
            Clearance, m; negative where the disc overlaps an obstacle.
        """
        return self._scene.clearance(poses, radius)

    def potential(self, sources: object, currents: object, points: object) -> np.ndarray:
        """Perturbation potential (V, complex) of any electrode set at in-water points.

        Parameters
        ----------
        sources : array_like, shape ``(..., J, 2)``
            Electrode positions in metres (point electrodes at z = 0 in ``2.5d``).
        currents : array_like, shape ``(J,)``
            Electrode currents in A (A/m in ``2d``).
        points : array_like, shape ``(..., M, 2)``
            Where to evaluate, broadcast against the batch of ``sources``.

        Returns
        -------
        numpy.ndarray of complex, shape ``(..., M)``
            The perturbation potential, V.

        Raises
        ------
        GeometryError
            If a source or point lies inside or on an obstacle.
        """
        src, cur, pts = self._batch(sources, currents, points)
        return self._evaluate(src[0], cur, pts[0]).reshape(*src[1], pts[0].shape[1])

    def modal_potential(self, sources: object, currents: object, points: object,
                        wavenumber: float) -> np.ndarray:
        """The 2D modal perturbation ``ũ_s(x; k)`` of one wavenumber.

        Complex, V·m for point currents (the rule's weights are 1/m), V for line currents;
        for checks of a single transmission problem. Shapes as :meth:`potential`.

        Parameters
        ----------
        sources : array_like, shape ``(..., J, 2)``
            Electrode positions, m.
        currents : array_like, shape ``(J,)``
            Electrode currents, A (A/m in ``2d``).
        points : array_like, shape ``(..., M, 2)``
            Where to evaluate (m), broadcast against the batch of ``sources``.
        wavenumber : float
            The wavenumber k, 1/m (finite, ≥ 0; 0 is the 2D Laplace problem). One of the
            rule's wavenumbers reuses its factorisation; any other is factorised here.

        Returns
        -------
        numpy.ndarray of complex, shape ``(..., M)``
        """
        k = float(wavenumber)
        if k < 0 or not np.isfinite(k):
            raise ParameterError("wavenumber", wavenumber, "must be finite and ≥ 0")
        src, cur, pts = self._batch(sources, currents, points)
        if self._panels.count == 0:
            return np.zeros((*src[1], pts[0].shape[1]), dtype=complex)
        match = [s for s in self._systems if s.wavenumber == k]
        system = match[0] if match else factorise(self._panels, k, self._precision)
        value = perturbation(self._panels, system, src[0], cur, pts[0]) / self.water_admittivity
        return value.reshape(*src[1], pts[0].shape[1])

    # -- internals ------------------------------------------------------------------------

    def _batch(self, sources, currents, points):
        src = as_finite_array("sources", sources, last_dim=2)
        pts = as_finite_array("points", points, last_dim=2)
        cur = as_finite_array("currents", currents)
        if src.ndim < 2 or pts.ndim < 2:
            raise ParameterError("sources", src.shape, "sources and points need shape (..., n, 2)")
        if cur.shape != (src.shape[-2],):
            raise ParameterError("currents", cur.shape, f"must have shape ({src.shape[-2]},)")
        batch = np.broadcast_shapes(src.shape[:-2], pts.shape[:-2])
        src = np.broadcast_to(src, (*batch, *src.shape[-2:])).reshape(-1, *src.shape[-2:])
        pts = np.broadcast_to(pts, (*batch, *pts.shape[-2:])).reshape(-1, *pts.shape[-2:])
        for name, values in (("sources", src), ("points", pts)):
            inside = self._scene.signed_distance(values) <= 0.0
            if np.any(inside):
                where = np.argwhere(inside)[0]
                raise GeometryError(name, values[tuple(where)].tolist(),
                                    "lies inside or on an obstacle (must be in the water)")
        return ((np.ascontiguousarray(src), batch), np.ascontiguousarray(cur),
                (np.ascontiguousarray(pts), batch))

    def _evaluate(self, sources: np.ndarray, currents: np.ndarray, points: np.ndarray,
                  centres: np.ndarray | None = None, scale: float = 0.0) -> np.ndarray:
        out = np.zeros(points.shape[:2], dtype=complex)
        if self._panels.count == 0:
            return out
        # For a few poses the products with the inverses are small: threaded BLAS gains nothing
        # there and, alternating with numba's threads, oversubscribes the cores (3-4x slower per
        # call on two cores, the case of a navigation loop). Large batches and the
        # factorisation keep their threads.
        # Such a product reads every inverse once per wavenumber (memory-bound): a few threads
        # share the wavenumbers, each calling serial BLAS, whose threads do not spin
        # (``electrolocation run field-conductive``'s fallback poses, 2 cores: half the time).
        serial = len(sources) < SERIAL_BLAS_BELOW
        with threadpool_limits(limits=1 if serial else None, user_api="blas"):
            return self._accumulate(out, sources, currents, points, centres, scale,
                                    SOLVE_THREADS if serial else 1)

    def _accumulate(self, out, sources, currents, points, centres, scale,
                    threads: int = 1) -> np.ndarray:
        # The three phases in turn, each over every wavenumber of a group of poses: the
        # right-hand sides and the potentials are numba's (threaded), the solves BLAS's. Both
        # runtimes' threads keep spinning for a while after a call, slowing the other's: phase
        # by phase they alternate once per group, not twice per wavenumber (a build of
        # obstacle-field's fast table, 2 cores: 146 poses/s instead of 81, measured).
        panels, systems = self._panels, self._systems
        rows = sum(system.size for system in systems)
        group = max(1, min(self._chunk, GROUP_BYTES // (16 * max(rows, 1))))
        for first in range(0, len(sources), group):
            part = slice(first, first + group)
            near = None if centres is None else centres[part]
            rhs = [right_hand_side(panels, system, sources[part], currents, near, scale)
                   for system in systems]
            densities = _solve_all(systems, rhs, threads)
            del rhs
            for system, weight, density in zip(systems, self._rule.weights, densities,
                                                strict=True):
                out[part] += weight * single_layer_at(panels, system, density, points[part],
                                                      near, scale)
        return out / self.water_admittivity

    def _check_clearance(self, sensor: RingSensor, pose: Pose) -> None:
        gap = self._scene.clearance(pose, sensor.radius)
        if np.any(gap <= 0.0):
            index = int(np.flatnonzero(gap <= 0.0)[0])
            centre = np.array([[pose.x[index], pose.y[index]]])
            nearest = self._scene.obstacles[int(self._scene.nearest_obstacle(centre)[0])]
            raise GeometryError(
                "poses", [float(pose.x[index]), float(pose.y[index]), float(pose.theta[index])],
                f"pose {index} (x, y, theta): the sensor disc (radius {sensor.radius:g} m) "
                f"overlaps or touches obstacle {nearest.name!r} (clearance {gap[index]:.3g} m)",
            )

    def _warn_accuracy(self, points: np.ndarray, pose: Pose, sensor: RingSensor) -> None:
        if self._panels.count == 0:
            return
        distance = np.empty(points.shape[:2])
        index = np.empty(points.shape[:2], dtype=np.int64)
        nearest_panel(points, self._panels.start, self._panels.tangent, self._panels.chord,
                      distance, index)
        length = self._panels.length[index]
        ratio = distance / length
        worst = np.unravel_index(int(np.argmin(ratio)), ratio.shape)
        body = self._panels.bodies[int(self._panels.body[index[worst]])]
        where = (f"pose {worst[0]} {pose.as_array()[worst[0]].round(6).tolist()}: "
                 f"{'receptor ' + str(worst[1]) if worst[1] < sensor.receptors else 'electrode'}")
        if ratio[worst] < RESOLUTION:
            warnings.warn(
                f"{where} is {1e3 * distance[worst]:.3g} mm from obstacle {body.label}, whose "
                f"panels are {1e3 * length[worst]:.3g} mm long: images are accurate to ~1 % only "
                f"at ≥ {RESOLUTION:g} panel length; use panel_size ≤ "
                f"{1e3 * distance.min() / RESOLUTION:.2g} mm", AccuracyWarning, stacklevel=3,
            )
        closest = np.unravel_index(int(np.argmin(distance)), distance.shape)
        if self._rule.kind != "2d" and distance[closest] < self._rule.min_distance:
            warnings.warn(
                f"pose {closest[0]}: a receptor or electrode is {1e3 * distance[closest]:.3g} mm"
                f" from a boundary, closer than the {1e3 * self._rule.min_distance:.3g} mm the "
                "wavenumber rule resolves; pass a smaller min_distance", AccuracyWarning,
                stacklevel=3,
            )
