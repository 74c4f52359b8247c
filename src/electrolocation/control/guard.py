"""A safety guard on the turn-rate command: the distance field of the nearest stored image.

The gap estimator (``docs/navigation.md``, "Navigating clutter") steers well, but it reads
the ring's nearness, not the geometry, and a few of its commands in clutter run into an
obstacle it has already seen. :class:`NearestImageGuard` checks each command against a
*lookup*: images simulated at many poses in random fields, each stored with the true
egocentric distance field around the ring (:class:`ImageLookup`, built by
:mod:`electrolocation.control.lookup`). Each control step:

1. the image's features (:func:`image_features`: the logarithm of each receptor's deviation
   from the ring's median, over a reference voltage) select the stored image nearest to it
   (Euclidean, a k-d tree), and so a distance field ``d(x, y)`` in the vehicle's frame, m;
2. the command, held for ``horizon`` metres of travel, is a circular arc
   (:func:`arc_points`); its *clearance* is the smallest ``d − ring_radius`` on it
   (bilinear in the grid, :meth:`EgocentricGrid.sample`);
3. if that clearance is below ``clearance``, the guard looks at ``rates`` constant rates over
   ``±turn_rate_limit``: it takes the one nearest to the command whose arc keeps ``clearance``,
   else the one with the largest clearance — but only if that is at least ``gain`` better
   than the command's own (a field that is no better anywhere is no reason to override).

The guard never looks at a map or an odometry pose: one image gives the field, the arcs are
fixed in the vehicle's frame, and a step costs one tree query and a few hundred bilinear
samples per trajectory. ``docs/navigation.md`` ("The nearest-image guard") gives the values
and what they did on the random fields.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_int_at_least, check_nonnegative, check_positive
from ..errors import ParameterError

__all__ = ["FEATURE_FLOOR", "EgocentricGrid", "ImageLookup", "NearestImageGuard", "arc_points",
           "image_features"]

#: Added to the normalised deviations before the logarithm, so that a receptor at the ring's
#: median (deviation 0) has a finite feature: ``log(1e-3)``, a deviation of a thousandth of the
#: reference voltage.
FEATURE_FLOOR = 1e-3


def image_features(images: np.ndarray, reference_voltage: float) -> np.ndarray:
    """The lookup's features of electric images: ``log(|V − median(V)| / V_ref + 1e-3)``.

    The median over the ring removes what every receptor shares (the sensor's own field, a far
    wall); the logarithm makes the distance between two images a ratio of their deviations,
    so that a far obstacle's small image and a near one's large one are told apart alike.

    Parameters
    ----------
    images : ndarray, shape ``(K, m)``
        Electric images, V.
    reference_voltage : float
        ``V_ref``, V (the gap estimator's nearness voltage).

    Returns
    -------
    ndarray, shape ``(K, m)``
        The features (dimensionless).
    """
    images = np.asarray(images, dtype=float)
    if images.ndim != 2:
        raise ParameterError("images", f"array of shape {images.shape}",
                             "must have shape (K, m): one image per row")
    volts = check_positive("reference_voltage", reference_voltage)
    deviation = np.abs(images - np.median(images, axis=1, keepdims=True)) / volts
    return np.log(deviation + FEATURE_FLOOR)


@dataclass(frozen=True)
class EgocentricGrid:
    """A regular grid of points in the vehicle's frame (``x`` ahead, ``y`` to the left), m.

    Parameters
    ----------
    x : ndarray, shape ``(nx,)``
        Increasing, evenly spaced ahead-coordinates, m (at least 2).
    y : ndarray, shape ``(ny,)``
        Increasing, evenly spaced left-coordinates, m (at least 2).
    """

    x: np.ndarray
    y: np.ndarray

    def __post_init__(self) -> None:
        for name in ("x", "y"):
            values = np.asarray(getattr(self, name), dtype=float)
            steps = np.diff(values)
            if (values.ndim != 1 or values.size < 2 or not np.all(np.isfinite(values))
                    or np.any(steps <= 0) or not np.allclose(steps, steps[0], rtol=1e-6)):
                raise ParameterError(name, values.tolist() if values.size < 8 else values.shape,
                                     "must be at least 2 increasing, evenly spaced values")
            values.setflags(write=False)
            object.__setattr__(self, name, values)

    @classmethod
    def around(cls, *, behind: float, ahead: float, side: float,
               spacing: float) -> EgocentricGrid:
        """The grid ``x ∈ [−behind, ahead]``, ``y ∈ [−side, side]`` at ``spacing``.

        Parameters
        ----------
        behind, ahead, side, spacing : float
            m; the far edges are rounded to whole spacings.

        Returns
        -------
        EgocentricGrid
        """
        spacing = check_positive("spacing", spacing)
        back = round(check_nonnegative("behind", behind) / spacing)
        front = round(check_positive("ahead", ahead) / spacing)
        half = round(check_positive("side", side) / spacing)
        return cls(np.arange(-back, front + 1) * spacing, np.arange(-half, half + 1) * spacing)

    @property
    def shape(self) -> tuple[int, int]:
        """``(nx, ny)``."""
        return (self.x.size, self.y.size)

    @property
    def points(self) -> np.ndarray:
        """Every grid point, shape ``(nx · ny, 2)``, m, ``x`` slowest (C order of a field)."""
        gx, gy = np.meshgrid(self.x, self.y, indexing="ij")
        return np.column_stack([gx.ravel(), gy.ravel()])

    def sample(self, fields: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Bilinear values of ``fields`` at ``points`` (clamped to the grid's edges).

        Parameters
        ----------
        fields : ndarray, shape ``(K, nx, ny)``
            One field per row.
        points : ndarray, shape ``(K, P, 2)``
            Points of each row, in the vehicle's frame, m.

        Returns
        -------
        ndarray, shape ``(K, P)``
        """
        fields = np.asarray(fields)
        points = np.asarray(points, dtype=float)
        rows = np.arange(fields.shape[0])[:, None]
        corner = []
        for axis, values in enumerate((self.x, self.y)):
            step = values[1] - values[0]
            where = (np.clip(points[..., axis], values[0], values[-1]) - values[0]) / step
            low = np.clip(np.floor(where).astype(int), 0, values.size - 2)
            corner.append((low, where - low))
        (i, tx), (j, ty) = corner
        return ((1 - tx) * (1 - ty) * fields[rows, i, j] + tx * (1 - ty) * fields[rows, i + 1, j]
                + (1 - tx) * ty * fields[rows, i, j + 1] + tx * ty * fields[rows, i + 1, j + 1])


class ImageLookup:
    """Stored images' features with the true distance field around the ring at each.

    Parameters
    ----------
    features : ndarray, shape ``(n, m)``
        :func:`image_features` of ``n`` simulated images of ``m`` receptors.
    fields : ndarray, shape ``(n, nx, ny)``
        At each image's pose, the signed distance from every point of ``grid`` to the nearest
        obstacle (negative inside one), m.
    grid : EgocentricGrid
        Where the fields are sampled, in the vehicle's frame.
    reference_voltage : float
        The features' ``V_ref``, V.
    """

    def __init__(self, features: np.ndarray, fields: np.ndarray, grid: EgocentricGrid,
                 reference_voltage: float) -> None:
        features = np.asarray(features, dtype=np.float32)
        fields = np.asarray(fields, dtype=np.float32)
        if features.ndim != 2 or features.shape[0] < 1 or not np.all(np.isfinite(features)):
            raise ParameterError("features", f"array of shape {features.shape}",
                                 "must be finite, of shape (n, m) with n ≥ 1")
        if not isinstance(grid, EgocentricGrid):
            raise ParameterError("grid", type(grid).__name__, "must be an EgocentricGrid")
        if fields.shape != (features.shape[0], *grid.shape) or not np.all(np.isfinite(fields)):
            raise ParameterError("fields", f"array of shape {fields.shape}",
                                 f"must be finite, of shape {(features.shape[0], *grid.shape)}")
        from scipy.spatial import cKDTree

        self.features = features
        self.fields = fields
        self.grid = grid
        self.reference_voltage = check_positive("reference_voltage", reference_voltage)
        self._tree = cKDTree(features)

    @property
    def size(self) -> int:
        """Number of stored images."""
        return self.features.shape[0]

    @property
    def receptors(self) -> int:
        """Receptors per image."""
        return self.features.shape[1]

    def nearest(self, images: np.ndarray, neighbours: int = 1) -> np.ndarray:
        """The stored fields of the images nearest to ``images`` (in features).

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Electric images, V.
        neighbours : int, default 1
            How many nearest stored images; with more than one, their fields' pointwise
            minimum (the nearest object any of them puts there).

        Returns
        -------
        ndarray, shape ``(K, nx, ny)``
            Distance fields, m.
        """
        neighbours = check_int_at_least("neighbours", neighbours, 1)
        features = image_features(images, self.reference_voltage)
        if features.shape[1] != self.receptors:
            raise ParameterError("images", f"array of shape {features.shape}",
                                 f"must have {self.receptors} receptors per row (the lookup's)")
        _, index = self._tree.query(features, k=neighbours)
        index = np.asarray(index, dtype=int).reshape(features.shape[0], -1)
        return self.fields[index].min(axis=1)

    def __repr__(self) -> str:
        return (f"ImageLookup({self.size} images, {self.receptors} receptors, "
                f"grid {self.grid.shape[0]}×{self.grid.shape[1]})")


def arc_points(rates: np.ndarray, *, speed: float, horizon: float, points: int) -> np.ndarray:
    """Points of constant-rate arcs from the vehicle, in its frame.

    The unicycle's exact motion (:meth:`~electrolocation.vehicle.Unicycle.step`) from the
    origin facing ``+x``, sampled at ``points`` equal steps of travel up to ``horizon``.

    Parameters
    ----------
    rates : ndarray, shape ``(...)``
        Turn rates, rad/s.
    speed : float
        Forward speed, m/s.
    horizon : float
        Travel along each arc, m.
    points : int
        Samples per arc (the last at ``horizon``).

    Returns
    -------
    ndarray, shape ``(..., points, 2)``
        ``(x, y)``, m.
    """
    speed = check_positive("speed", speed)
    horizon = check_positive("horizon", horizon)
    points = check_int_at_least("points", points, 1)
    time = horizon / speed * np.arange(1, points + 1) / points
    turn = np.asarray(rates, dtype=float)[..., None] * time
    chord = speed * time * np.sinc(turn / (2.0 * np.pi))
    return np.stack([chord * np.cos(turn / 2.0), chord * np.sin(turn / 2.0)], axis=-1)


class NearestImageGuard:
    """Override turn-rate commands whose arc the nearest image's field says is too close.

    See the module docstring for the rule.

    Parameters
    ----------
    lookup : ImageLookup
        The stored images and their distance fields.
    ring_radius : float
        The sensor ring's radius, m (an arc's clearance is the field minus it).
    speed : float
        The vehicle's speed, m/s.
    turn_rate_limit : float
        The vehicle's turn-rate limit, rad/s (the commands checked are clipped to it).
    horizon : float
        Travel over which a command is held for the check, m.
    clearance : float
        Clearance an arc must keep, m.
    gain : float
        How much more clearance an alternative must give before it overrides, m.
    rates : int, default 21
        Alternative constant rates over ``±turn_rate_limit`` (odd: straight ahead is one).
    points : int, default 8
        Samples per arc.
    neighbours : int, default 1
        Stored images consulted (:meth:`ImageLookup.nearest`).
    """

    def __init__(self, lookup: ImageLookup, *, ring_radius: float, speed: float,
                 turn_rate_limit: float, horizon: float, clearance: float, gain: float,
                 rates: int = 21, points: int = 8, neighbours: int = 1) -> None:
        if not isinstance(lookup, ImageLookup):
            raise ParameterError("lookup", type(lookup).__name__, "must be an ImageLookup")
        self.lookup = lookup
        self.ring_radius = check_positive("ring_radius", ring_radius)
        self.speed = check_positive("speed", speed)
        self.turn_rate_limit = check_positive("turn_rate_limit", turn_rate_limit)
        self.horizon = check_positive("horizon", horizon)
        self.clearance = check_nonnegative("clearance", clearance)
        self.gain = check_nonnegative("gain", gain)
        count = check_int_at_least("rates", rates, 3)
        if count % 2 == 0:
            raise ParameterError("rates", count, "must be odd (straight ahead is one of them)")
        self.points = check_int_at_least("points", points, 1)
        self.neighbours = check_int_at_least("neighbours", neighbours, 1)
        self.rates = np.linspace(-self.turn_rate_limit, self.turn_rate_limit, count)
        self._arcs = arc_points(self.rates, speed=self.speed, horizon=self.horizon,
                                points=self.points)
        self.overrides = 0

    def arc_clearance(self, fields: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """Smallest ``field − ring_radius`` along each row's arcs.

        Parameters
        ----------
        fields : ndarray, shape ``(K, nx, ny)``
            Distance fields, m.
        rates : ndarray, shape ``(K, R)``
            Turn rates per row, rad/s (clipped to the limit).

        Returns
        -------
        ndarray, shape ``(K, R)``
            Clearances, m.
        """
        rates = np.clip(np.asarray(rates, dtype=float), -self.turn_rate_limit,
                        self.turn_rate_limit)
        return self._clearance(fields, arc_points(rates, speed=self.speed,
                                                  horizon=self.horizon, points=self.points))

    def _clearance(self, fields: np.ndarray, arcs: np.ndarray) -> np.ndarray:
        """:meth:`arc_clearance` of arcs already drawn: ``arcs`` of shape ``(K, R, points, 2)``."""
        rows, count = arcs.shape[:2]
        values = self.lookup.grid.sample(fields, arcs.reshape(rows, count * self.points, 2))
        return values.reshape(rows, count, self.points).min(axis=-1) - self.ring_radius

    def apply(self, commands: np.ndarray, images: np.ndarray) -> np.ndarray:
        """The guarded commands.

        Parameters
        ----------
        commands : ndarray, shape ``(K,)``
            Turn-rate commands, rad/s.
        images : ndarray, shape ``(K, m)``
            The images they were computed from, V.

        Returns
        -------
        ndarray, shape ``(K,)``
            The commands, each either unchanged or one of :attr:`rates`, rad/s.
        """
        commands = np.asarray(commands, dtype=float)
        images = np.asarray(images, dtype=float)
        if commands.ndim != 1 or images.ndim != 2 or images.shape[0] != commands.shape[0]:
            raise ParameterError("images", f"array of shape {images.shape}",
                                 f"must have one row per command ({commands.shape[0]})")
        out = commands.copy()
        if commands.size == 0:
            return out
        fields = self.lookup.nearest(images, self.neighbours)
        wanted = np.clip(commands, -self.turn_rate_limit, self.turn_rate_limit)
        own = self.arc_clearance(fields, wanted[:, None])[:, 0]
        check = np.flatnonzero(own < self.clearance)
        if check.size == 0:
            return out
        every = self._clearance(fields[check],
                                np.broadcast_to(self._arcs, (check.size, *self._arcs.shape)))
        better = every.max(axis=1) > own[check] + self.gain
        safe = every >= self.clearance
        distance = np.abs(self.rates[None, :] - wanted[check, None])
        nearest_safe = np.argmin(np.where(safe, distance, np.inf), axis=1)
        widest = np.argmax(every, axis=1)
        choice = np.where(safe.any(axis=1), nearest_safe, widest)
        override = check[better]
        out[override] = self.rates[choice[better]]
        self.overrides += int(override.size)
        return out

    def __repr__(self) -> str:
        return (f"NearestImageGuard({self.lookup!r}, horizon={self.horizon:g} m, "
                f"clearance={self.clearance:g} m, gain={self.gain:g} m, "
                f"rates={self.rates.size})")
