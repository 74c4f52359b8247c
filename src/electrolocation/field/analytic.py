"""Analytic electric images by the method of images (Chapter 2).

Three environments, each a :class:`~electrolocation.field.base.FieldModel`:

* :class:`Wall` — an infinite plane wall on ``y = 0``, sensor at ``y > 0`` (Eq. 2.7–2.10);
* :class:`Tunnel` — plane walls at ``y = ±a``, ``a`` the **half**-width (Eq. 2.11–2.16); the
  infinite image series is summed to a stated relative tolerance (see :mod:`._lattice`);
* :class:`Arena` — a sphere of radius ``a`` centred at the origin, sensor in its equatorial plane
  (§2.3.2), with exact Kelvin images (see the class notes for how this differs from Eq. 2.4).

Boundaries are ``"conductor"`` (grounded: opposite-sign images) or ``"insulator"`` (no normal
current: same-sign images for planes). All electrodes are 3D point currents in water of
conductivity σ, so an image charge ``q`` at distance ``r`` contributes ``q / (4π σ r)`` volts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from .._validation import (
    as_finite_array,
    check_choice,
    check_int_at_least,
    check_nonnegative,
    check_positive,
)
from ..errors import GeometryError, ParameterError
from ..geometry import Pose, as_pose
from ..materials import PRESETS, Material
from ..sensor import RingSensor
from ._lattice import image_family_sums as _image_family_sums

__all__ = ["BOUNDARIES", "MODELS", "Arena", "Tunnel", "TunnelEvaluation", "Wall", "make_model"]

#: Valid boundary kinds and the sign of a plane's image charges.
BOUNDARIES = {"conductor": -1.0, "insulator": 1.0}


def _volts_per_unit(medium: Material) -> float:
    sigma = medium.conductivity
    if sigma <= 0.0:
        raise ParameterError("medium", medium, "the surrounding medium must conduct (σ > 0)")
    return 1.0 / (4.0 * np.pi * sigma)


def _flatten(sensor: RingSensor, poses: Pose | object) -> tuple[Pose, np.ndarray, np.ndarray]:
    if not isinstance(sensor, RingSensor):
        raise ParameterError("sensor", sensor, "must be a RingSensor")
    pose = as_pose(poses)
    charges = np.ascontiguousarray(sensor.electrode_positions(pose.reshape(-1)))
    receptors = np.ascontiguousarray(charges[:, 1:])
    return pose, receptors, charges


def _points(pose: Pose, points: object) -> np.ndarray:
    """Evaluation points broadcast to the pose batch, flattened to shape (N, P, 2)."""
    array = as_finite_array("points", points)
    if array.ndim < 2 or array.shape[-1] != 2:
        raise ParameterError("points", array.shape, "must have shape (..., P, 2)")
    array = np.broadcast_to(array, (*pose.shape, *array.shape[-2:]))
    return np.ascontiguousarray(array.reshape(-1, *array.shape[-2:]))


#: Below this many poses the kernel runs on one thread: a parallel region costs more than it
#: saves for small batches, and far more (milliseconds) when the other cores are busy.
SERIAL_BELOW = 64


def image_family_sums(*args):
    """Call the lattice kernel, on one thread for small batches (see :data:`SERIAL_BELOW`)."""
    if args[0].shape[0] >= SERIAL_BELOW:
        return _image_family_sums(*args)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _image_family_sums(*args)
    finally:
        numba.set_num_threads(threads)


def _self_points(sensor: RingSensor, where: np.ndarray, charges: np.ndarray) -> bool:
    """Whether the evaluation points are the (equal-current) receptor electrodes themselves."""
    currents = sensor.electrode_currents[1:]
    return bool(
        where.shape == charges[:, 1:].shape
        and np.all(currents == currents[0])
        and np.array_equal(where, charges[:, 1:])
    )


def _report_outside(pose: Pose, bad: np.ndarray, what: str) -> None:
    if np.any(bad):
        index = int(np.flatnonzero(bad.reshape(-1))[0])
        flat = pose.reshape(-1)
        values = f"[{flat.x[index]:.6g}, {flat.y[index]:.6g}, {flat.theta[index]:.6g}]"
        raise GeometryError(
            "poses", values, f"pose {index} (x, y, theta): a receptor lies on or beyond {what}"
        )


def _plane_boundary(parameter: str, boundary: str) -> float:
    return BOUNDARIES[check_choice(parameter, boundary, BOUNDARIES)]


@dataclass(frozen=True)
class Wall:
    """A single infinite plane wall on ``y = 0`` (Eq. 2.7–2.10); the sensor must be at ``y > 0``.

    Parameters
    ----------
    boundary : {"conductor", "insulator"}
        Grounded conductor (image multipole of opposite sign, Eq. 2.9) or insulator (same sign;
        the insulating image is exactly the negative of the conducting one).
    medium : Material
        The water (only its conductivity enters).
    """

    boundary: str = "conductor"
    medium: Material = field(default=PRESETS["water"])

    def __post_init__(self) -> None:
        _plane_boundary("boundary", self.boundary)
        _volts_per_unit(self.medium)

    def image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Electric image in volts, shape ``(..., m)``.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout and currents).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., m)``
            Electric image at the ``m`` receptors, V.
        """
        pose, receptors, charges = _flatten(sensor, poses)
        _report_outside(pose, np.any(receptors[..., 1] <= 0.0, axis=-1), "the wall at y = 0")
        return self._sum(sensor, charges, receptors).reshape(*pose.shape, sensor.receptors)

    def image_potential(
        self, sensor: RingSensor, poses: Pose | object, points: object
    ) -> np.ndarray:
        """Potential (V) of the image charges at in-plane ``points`` of shape ``(..., P, 2)``.

        Unlike :meth:`image`, the points may lie anywhere (on the wall, too).

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout and currents).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).
        points : array_like, shape ``(..., P, 2)``
            In-plane evaluation points (m), broadcast against the pose batch.

        Returns
        -------
        ndarray, shape ``(..., P)``
            Potential of the image charges at the points, V.
        """
        pose, _, charges = _flatten(sensor, poses)
        where = _points(pose, points)
        return self._sum(sensor, charges, where).reshape(*pose.shape, where.shape[-2])

    def _sum(self, sensor: RingSensor, charges: np.ndarray, where: np.ndarray) -> np.ndarray:
        sign = BOUNDARIES[self.boundary]
        families = np.array([[-1.0, 0.0, 0.0, sign, 0.0]])
        image, _, _ = image_family_sums(
            where, charges, sensor.electrode_currents, families, 0.0, 0, 0, 0,
            _self_points(sensor, where, charges),
        )
        return _volts_per_unit(self.medium) * image

    def clearance(self, poses: Pose | object, radius: float) -> np.ndarray:
        """Gap in metres between a disc of ``radius`` and the wall, shape ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses.
        radius : float
            Disc radius in metres (finite, ≥ 0).

        Returns
        -------
        numpy.ndarray
            Negative where the disc overlaps the wall.
        """
        radius = check_nonnegative("radius", radius)
        return as_pose(poses).y - radius


@dataclass(frozen=True)
class TunnelEvaluation:
    """A tunnel image together with how its series was summed.

    Parameters
    ----------
    image : ndarray, shape ``(..., m)``
        Image in volts (``(..., P)`` when evaluated at given points).
    terms : ndarray of int, shape ``(...)``
        Number of direct image orders per side used for each pose.
    error_estimate : ndarray, shape ``(...)``
        Estimated relative truncation error (max-norm) per pose.
    """

    #: Image in volts, shape ``(..., m)``.
    image: np.ndarray
    #: Number of direct image orders per side used for each pose, shape ``(...)``.
    terms: np.ndarray
    #: Estimated relative truncation error (max-norm) per pose, shape ``(...)``.
    error_estimate: np.ndarray


@dataclass(frozen=True)
class Tunnel:
    """A straight tunnel with plane walls at ``y = ±half_width`` (Eq. 2.11–2.16).

    The walls reflect into each other, giving an infinite series of image multipoles repeating
    every ``4a`` (``8a`` when the two walls differ). The series is summed directly up to ``L``
    image orders per side and the remainder in closed form (Euler–Maclaurin, see
    :mod:`electrolocation.field._lattice`); ``L`` is increased until the estimated relative error
    of the image (max-norm over receptors) is at most ``rtol``.

    Parameters
    ----------
    half_width : float
        Half-width ``a`` in metres (walls at ``y = ±a``).
    boundary : {"conductor", "insulator"}
        Material of both walls, unless ``upper``/``lower`` are given.
    upper, lower : {"conductor", "insulator"}, optional
        Material of the wall at ``y = +a`` / ``y = −a`` (a mixed tunnel).
    rtol : float, default 1e-6
        Relative truncation tolerance of the image series.
    medium : Material
        The water (only its conductivity enters).
    max_terms : int, default 200
        Most direct image orders per side; the sum stops there even when ``rtol`` is not met
        (see :attr:`TunnelEvaluation.error_estimate`).
    """

    half_width: float = 0.15
    boundary: str = "conductor"
    upper: str | None = None
    lower: str | None = None
    rtol: float = 1e-6
    medium: Material = field(default=PRESETS["water"])
    max_terms: int = 200

    def __post_init__(self) -> None:
        object.__setattr__(self, "half_width", check_positive("half_width", self.half_width))
        _plane_boundary("boundary", self.boundary)
        for name in ("upper", "lower"):
            value = getattr(self, name)
            if value is None:
                object.__setattr__(self, name, self.boundary)
            else:
                _plane_boundary(name, value)
        rtol = check_positive("rtol", self.rtol)
        if rtol >= 1.0:
            raise ParameterError("rtol", rtol, "must be below 1")
        object.__setattr__(self, "rtol", rtol)
        check_int_at_least("max_terms", self.max_terms, 1)
        _volts_per_unit(self.medium)

    def _families(self) -> np.ndarray:
        a = self.half_width
        s_up = BOUNDARIES[self.upper]
        s_lo = BOUNDARIES[self.lower]
        if s_up == s_lo:
            # direct copies y + 4al (l != 0) and mirrored copies 2a - y + 4al
            return np.array([[1.0, 0.0, 4 * a, 1.0, 1.0], [-1.0, 2 * a, 4 * a, s_up, 0.0]])
        return np.array(
            [
                [1.0, 0.0, 8 * a, 1.0, 1.0],
                [1.0, 4 * a, 8 * a, s_up * s_lo, 0.0],
                [-1.0, 2 * a, 8 * a, s_up, 0.0],
                [-1.0, 6 * a, 8 * a, s_lo, 0.0],
            ]
        )

    def evaluate(
        self,
        sensor: RingSensor,
        poses: Pose | object,
        *,
        terms: int | None = None,
        points: object | None = None,
    ) -> TunnelEvaluation:
        """Image with summation diagnostics.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout and currents).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).
        terms : int, optional
            Use exactly this many direct image orders per side instead of the tolerance.
        points : array_like, shape ``(..., P, 2)``, optional
            Evaluate the image potential at these in-plane points (anywhere, walls included)
            instead of at the receptors; the receptors must still lie inside the tunnel.

        Returns
        -------
        TunnelEvaluation
            The image (V), the orders used and the estimated truncation error.
        """
        pose, receptors, charges = _flatten(sensor, poses)
        _report_outside(
            pose,
            np.any(np.abs(receptors[..., 1]) >= self.half_width, axis=-1),
            f"a tunnel wall at y = ±{self.half_width:g} m",
        )
        where = receptors if points is None else _points(pose, points)
        fixed = -1 if terms is None else check_int_at_least("terms", terms, 1)
        image, used, error = image_family_sums(
            where,
            charges,
            sensor.electrode_currents,
            self._families(),
            self.rtol,
            2,
            self.max_terms,
            fixed,
            _self_points(sensor, where, charges),
        )
        shape = pose.shape
        return TunnelEvaluation(
            image=(_volts_per_unit(self.medium) * image).reshape(*shape, where.shape[-2]),
            terms=used.reshape(shape),
            error_estimate=error.reshape(shape),
        )

    def image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Electric image in volts, shape ``(..., m)``.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout and currents).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., m)``
            Electric image at the ``m`` receptors, V.
        """
        return self.evaluate(sensor, poses).image

    def image_potential(
        self, sensor: RingSensor, poses: Pose | object, points: object
    ) -> np.ndarray:
        """Potential (V) of the image charges at in-plane ``points`` of shape ``(..., P, 2)``.

        The points may lie anywhere inside the tunnel, walls included; the receptors must lie
        inside it.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout and currents).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).
        points : array_like, shape ``(..., P, 2)``
            In-plane evaluation points (m), broadcast against the pose batch.

        Returns
        -------
        ndarray, shape ``(..., P)``
            Potential of the image charges at the points, V.
        """
        return self.evaluate(sensor, poses, points=points).image

    def clearance(self, poses: Pose | object, radius: float) -> np.ndarray:
        """Gap in metres between a disc of ``radius`` and the nearer wall, shape ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses.
        radius : float
            Disc radius in metres (finite, ≥ 0).

        Returns
        -------
        numpy.ndarray
            Negative where the disc overlaps a wall.
        """
        radius = check_nonnegative("radius", radius)
        return self.half_width - np.abs(as_pose(poses).y) - radius


@dataclass(frozen=True)
class Arena:
    """A spherical arena of radius ``a`` centred at the origin; the sensor moves in ``z = 0``.

    **Conductor** (grounded sphere): every electrode with current ``q`` at ``ρ`` (``|ρ| < a``)
    has its own Kelvin image ``−(a/|ρ|)·q`` at ``a²ρ/|ρ|²``. Eq. 2.4 writes the factor as
    ``a/d = |ρ|/a`` with ``d = a²/|ρ|`` and gives all receptor images the same strength
    ``−Q′/m``; both are approximations the text makes. Here each electrode's image uses its own
    ``a/|ρ_k|``, which makes the potential vanish exactly on the sphere. The image potential is
    evaluated in the form ``−q a / sqrt(|ρ|²|x|² − 2a² x·ρ + a⁴)``, regular for an electrode at
    the centre (its image is the constant ``−q/a``).

    **Insulator** (no normal current through the sphere): the interior Neumann function,
    ``a/D + (1/a)·ln(2a² / (a² − x·ρ + D))`` with ``D = sqrt(|ρ|²|x|² − 2a² x·ρ + a⁴)``, whose
    normal derivative is the constant ``−1/a²`` on the sphere; the electrode currents sum to zero,
    so the constant flux cancels and the total normal current vanishes everywhere.

    Parameters
    ----------
    radius : float
        Arena radius ``a`` in metres.
    boundary : {"conductor", "insulator"}
        Grounded conducting sphere or insulating one.
    medium : Material
        The water (only its conductivity enters).
    """

    radius: float = 0.5
    boundary: str = "conductor"
    medium: Material = field(default=PRESETS["water"])

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", check_positive("radius", self.radius))
        check_choice("boundary", self.boundary, BOUNDARIES)
        _volts_per_unit(self.medium)

    def image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Electric image in volts, shape ``(..., m)``.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout and currents).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., m)``
            Electric image at the ``m`` receptors, V.
        """
        pose, receptors, charges = _flatten(sensor, poses)
        a = self.radius
        _report_outside(
            pose,
            np.any(np.hypot(receptors[..., 0], receptors[..., 1]) >= a, axis=-1),
            f"the arena boundary (radius {a:g} m)",
        )
        return self._sum(sensor, charges, receptors).reshape(*pose.shape, sensor.receptors)

    def image_potential(
        self, sensor: RingSensor, poses: Pose | object, points: object
    ) -> np.ndarray:
        """Potential (V) of the image charges at in-plane ``points`` of shape ``(..., P, 2)``.

        The points may lie on the sphere (but not outside it, where the Neumann form has no
        meaning).

        Parameters
        ----------
        sensor : RingSensor
            The sensor (electrode layout and currents).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).
        points : array_like, shape ``(..., P, 2)``
            In-plane evaluation points (m), broadcast against the pose batch.

        Returns
        -------
        ndarray, shape ``(..., P)``
            Potential of the image charges at the points, V.
        """
        pose, _, charges = _flatten(sensor, poses)
        where = _points(pose, points)
        return self._sum(sensor, charges, where).reshape(*pose.shape, where.shape[-2])

    def _sum(self, sensor: RingSensor, charges: np.ndarray, where: np.ndarray) -> np.ndarray:
        a = self.radius
        x = where[:, :, None, :]  # (N, P, 1, 2) evaluation points
        rho = charges[:, None, :, :]  # (N, 1, J, 2) electrodes
        x_dot_rho = np.sum(x * rho, axis=-1)
        big_d = np.sqrt(
            np.sum(rho * rho, axis=-1) * np.sum(x * x, axis=-1) - 2 * a * a * x_dot_rho + a**4
        )
        if self.boundary == "conductor":
            kernel = -a / big_d
        else:
            kernel = a / big_d + np.log(2 * a * a / (a * a - x_dot_rho + big_d)) / a
        return _volts_per_unit(self.medium) * (kernel @ sensor.electrode_currents)

    def clearance(self, poses: Pose | object, radius: float) -> np.ndarray:
        """Gap in metres between a disc of ``radius`` and the arena wall, shape ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses.
        radius : float
            Disc radius in metres (finite, ≥ 0).

        Returns
        -------
        numpy.ndarray
            Negative where the disc overlaps the wall.
        """
        radius = check_nonnegative("radius", radius)
        pose = as_pose(poses)
        return self.radius - np.hypot(pose.x, pose.y) - radius


#: Analytic models by CLI name.
MODELS = {"wall": Wall, "tunnel": Tunnel, "arena": Arena}


def make_model(name: str, **parameters: object) -> Wall | Tunnel | Arena:
    """Construct an analytic model by name (``"wall"``, ``"tunnel"`` or ``"arena"``).

    Parameters
    ----------
    name : {"wall", "tunnel", "arena"}
        The model's name (a key of :data:`MODELS`).
    **parameters
        Keyword arguments of the model's class (e.g. ``half_width`` for a tunnel).

    Returns
    -------
    Wall, Tunnel or Arena
    """
    check_choice("model", name, MODELS)
    return MODELS[name](**parameters)  # type: ignore[arg-type]
