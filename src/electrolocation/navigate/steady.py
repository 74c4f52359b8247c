"""Steady-state trajectories of a corridor (Algorithm 2, §4.3.2) and a reference measured on them.

In a corridor the steady state at station ``x`` is a pose ``(x, y, θ)`` at which both relative
state estimates vanish, ``ŷ = θ̂ = 0``: the pose the closed loop settles to. The thesis finds it
station by station with a per-component secant iteration (Algorithm 2). Next to small obstacles
there are several steady states (either side of the object, Figure 4.6 paths A, B, C), so this
module also scans the lateral span of each station for sign changes of ``ŷ`` (with ``θ̂ = 0``
solved at every scanned ``y``), refines them with :func:`scipy.optimize.brentq` and links the roots
of consecutive stations into branches. The search machinery lives in the private
:mod:`._steady_search`.

:class:`SteadyStateReference` turns the branches into a
:class:`~electrolocation.navigate.reference.Reference`: the actual relative states of a pose are
measured against the nearest point of the nearest branch (§4.3.2: "the appropriate patches of the
steady-state trajectories").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from tqdm.auto import tqdm

from .._validation import (
    as_finite_array,
    check_int_at_least,
    check_nonnegative,
    check_positive,
)
from ..errors import ParameterError
from ..geometry import Pose, wrap_angle
from ._steady_search import (
    PoseFunction,
    _Evaluator,
    _heading_function,
    _range_function,
    _Station,
    _Tracker,
)
from .reference import Reference

__all__ = [
    "SteadyState",
    "SteadyStateBranch",
    "SteadyStateReference",
    "steady_state_from_model",
    "steady_state_trajectory",
]


@dataclass(frozen=True)
class SteadyStateBranch:
    """One connected family of steady states over the stations of a :class:`SteadyState`.

    Parameters
    ----------
    label : str
        ``"A"``, ``"B"``, … in order of decreasing length (A is the longest).
    y : ndarray, shape ``(K,)``
        Steady-state lateral position in m at each station; NaN where the branch does not exist.
    theta : ndarray, shape ``(K,)``
        Steady-state heading in rad at each station; NaN where the branch does not exist.
    """

    label: str
    y: np.ndarray
    theta: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Stations at which the branch exists, boolean ``(K,)``."""
        return np.isfinite(self.y) & np.isfinite(self.theta)

    @property
    def count(self) -> int:
        """Number of stations at which the branch exists."""
        return int(np.count_nonzero(self.valid))


@dataclass(frozen=True)
class SteadyState:
    """Result of :func:`steady_state_trajectory`.

    Parameters
    ----------
    stations : ndarray, shape ``(K,)``
        The stations ``x`` in m, increasing.
    branches : tuple of SteadyStateBranch
        The branches, longest first (labels ``"A"``, ``"B"``, …).
    missing : tuple of (float, str)
        Stations ``x`` (m) where no steady state was found, with the reason.
    evaluations : int
        Number of poses whose estimates were evaluated (images computed).
    """

    stations: np.ndarray
    branches: tuple[SteadyStateBranch, ...]
    missing: tuple[tuple[float, str], ...] = ()
    evaluations: int = 0

    def branch(self, label: str) -> SteadyStateBranch:
        """The branch called ``label``.

        Parameters
        ----------
        label : str
            The branch's label.

        Returns
        -------
        SteadyStateBranch
            The branch.

        Raises
        ------
        ParameterError
            If no branch has that label.
        """
        for branch in self.branches:
            if branch.label == label:
                return branch
        raise ParameterError(
            "label", label, f"no such branch (have {', '.join(b.label for b in self.branches)})"
        )

    def reference(self) -> SteadyStateReference:
        """A :class:`SteadyStateReference` on these branches."""
        return SteadyStateReference(self)

    def report(self) -> str:
        """A short human-readable summary: branches with their x-extent, missing stations."""
        stations = self.stations
        lines = [
            f"steady state at {len(stations)} station(s), x in [{stations[0]:.4g}, "
            f"{stations[-1]:.4g}] m: {len(self.branches)} branch(es), "
            f"{len(self.missing)} station(s) missing, {self.evaluations} pose evaluations"
        ]
        for branch in self.branches:
            valid = branch.valid
            x = stations[valid]
            y = branch.y[valid]
            lines.append(
                f"  branch {branch.label}: x in [{x[0]:.4g}, {x[-1]:.4g}] m ({branch.count} "
                f"station(s)), y in [{y.min():.4g}, {y.max():.4g}] m"
            )
        for x, reason in self.missing:
            lines.append(f"  missing x = {x:.4g} m: {reason}")
        return "\n".join(lines)


# --- the search (machinery in ._steady_search) --------------------------------------------------


def steady_state_trajectory(
    estimates: PoseFunction,
    clearance: PoseFunction,
    stations: Sequence[float] | np.ndarray,
    *,
    lateral_range: tuple[float, float] | Callable[[float], Sequence[float]],
    heading: float | Callable[[float], float] = 0.0,
    tolerance: float = 1e-4,
    max_iterations: int = 40,
    scan: int = 41,
    min_clearance: float = 0.0,
    heading_span: float = np.pi / 3,
    max_jump: float | None = None,
    scan_every: int = 0,
    progress: bool = False,
) -> SteadyState:
    """Steady-state trajectories: poses where both estimates vanish (Algorithm 2, §4.3.2).

    At each station ``x`` the search, in order:

    1. **Continuation** (Algorithm 2): for every branch alive at the previous station, start at
       its previous solution ``(y₀, θ₀)``; step ``y₁ = y₀ − ŷ₀ / s_y``, ``θ₁ = θ₀ − θ̂₀ / s_θ``
       (``s`` the branch's last secant slopes, 1 on a fresh start), then
       ``y_k = y_{k−1} − ŷ_{k−1} (y_{k−1} − y_{k−2}) / (ŷ_{k−1} − ŷ_{k−2})`` and the same for
       θ, until ``|ŷ| ≤ tolerance`` **and** ``|θ̂| ≤ tolerance``; every iterate must stay in
       the lateral range and within ``heading_span`` of ``heading``. Where no branch is alive
       the start is the middle of ``lateral_range`` with ``heading``.
    2. **Scan** (at the first station, where no branch is alive, where a continuation fails —
       it leaves the range, reaches a pose within ``min_clearance`` of an obstacle, gives
       non-finite estimates, exceeds ``max_iterations`` or jumps by more than ``max_jump`` — and
       every ``scan_every`` stations): ``scan`` positions across the lateral range (skipping
       those within ``min_clearance`` of an obstacle); at each, ``θ̂ = 0`` is solved for θ within
       ``heading ± heading_span`` (bracketed false position, Anderson–Björck; positions without
       a sign change of θ̂ in that interval are dropped). Every sign change of ``ŷ(y, θ*(y))``
       between neighbouring usable positions is refined: first by the two-component secant
       from the interpolated root, kept within the bracket; failing that, by
       :func:`scipy.optimize.brentq` on ``y`` with the inner θ solve, kept only if
       ``|ŷ|, |θ̂| ≤ 10·tolerance`` there. That rejects poles, where ŷ changes sign through ±∞
       (or θ*(y) jumps) next to an obstacle.
    3. **Branches**: continued roots stay on their branch; every other root (closer than a
       quarter scan spacing to a kept root it is a duplicate) joins the nearest branch whose
       continuation failed if within ``max_jump`` of that branch's last ``y``, else starts a new
       branch. A branch with no root at a station ends there for good.

    Parameters
    ----------
    estimates : callable
        ``poses (N, 3) -> (N, 2)``: the estimates ``(ŷ, θ̂)`` (m, rad) at inertial poses, e.g.
        ``lambda p: estimator(model.image(sensor, p))`` (see :func:`steady_state_from_model`).
        Never called with a pose whose clearance is ``≤ min_clearance``.
    clearance : callable
        ``poses (N, 3) -> (N,)``: gap in m between the sensor disc and the nearest obstacle.
    stations : array_like, shape ``(K,)``
        Strictly increasing stations ``x`` in m.
    lateral_range : (float, float) or callable
        ``(y_lo, y_hi)`` in m, or ``x -> (y_lo, y_hi)``: the span of y searched at a station.
    heading : float or callable, default 0
        Heading (rad), or ``x -> heading``, the headings are searched about (the corridor's
        direction).
    tolerance : float, default 1e-4
        Convergence limit on ``|ŷ|`` (m) and ``|θ̂|`` (rad).
    max_iterations : int, default 40
        Most secant steps per solve.
    scan : int, default 41
        Number of scanned lateral positions (at least 3).
    min_clearance : float, default 0
        Poses whose clearance is at most this (m) are never evaluated.
    heading_span : float, default π/3
        Half-width (rad) of the heading interval searched about ``heading``.
    max_jump : float, optional
        Largest change of y (m) between consecutive stations on one branch; default
        ``|Δx|`` plus two scan spacings.
    scan_every : int, default 0
        Also scan every this many stations to discover new branches (0: only as above).
    progress : bool, default False
        Show a progress bar over the stations (``tqdm``; it appears only after 2 s).

    Returns
    -------
    SteadyState

    Raises
    ------
    ParameterError
        For invalid options (the message names the parameter), or callables returning arrays of
        the wrong shape.

    Notes
    -----
    Algorithm 2 as printed loops ``while |ŷ_k| > 10⁻⁴ and |θ̂_k| > 10⁻⁴``, which stops as soon as
    *either* estimate is small; here the iteration runs until *both* are within tolerance (the
    loop condition is "or"). The printed first step ``y₁ = y₀ + ŷ₀`` moves away from the root
    when ``ŷ`` estimates the displacement from the steady state (the package's sign convention);
    here it is ``y₁ = y₀ − ŷ₀ / s`` (a Newton step with the designed unit slope on a fresh
    start, the slope found at the previous station on a continued branch). The secant steps
    after it are the printed ones; the steady state found does not depend on the first step.

    A station whose whole lateral range is blocked (every scanned disc within ``min_clearance``
    of an obstacle) is reported in ``missing``; a branch whose continuation reaches a blocked
    pose ends there unless the scan finds its root again within ``max_jump``. The scan and
    continuation evaluate poses in batches (one call of ``estimates`` per iteration for all
    scanned positions or all branches); only the brentq fallback evaluates one pose at a time.
    """
    if not callable(estimates):
        raise ParameterError("estimates", estimates, "must be callable: poses (N, 3) -> (N, 2)")
    if not callable(clearance):
        raise ParameterError("clearance", clearance, "must be callable: poses (N, 3) -> (N,)")
    xs = as_finite_array("stations", stations)
    if xs.ndim != 1 or xs.size == 0:
        raise ParameterError("stations", stations, "must be a non-empty 1-D array of x (m)")
    if np.any(np.diff(xs) <= 0.0):
        raise ParameterError("stations", stations, "must be strictly increasing")
    span_of = _range_function(lateral_range)
    heading_of = _heading_function(heading)
    tolerance = check_positive("tolerance", tolerance)
    max_iterations = check_int_at_least("max_iterations", max_iterations, 1)
    scan = check_int_at_least("scan", scan, 3)
    min_clearance = check_nonnegative("min_clearance", min_clearance)
    heading_span = check_positive("heading_span", heading_span)
    if heading_span >= np.pi:
        raise ParameterError("heading_span", heading_span, "must be below π (rad)")
    if max_jump is not None:
        max_jump = check_positive("max_jump", max_jump)
    scan_every = check_int_at_least("scan_every", scan_every, 0)

    evaluate = _Evaluator(estimates, clearance, min_clearance)
    tracker = _Tracker(evaluate, len(xs), scan, max_jump, scan_every)
    with tqdm(total=len(xs), desc="steady state (Algorithm 2)", disable=not progress,
              delay=2.0, unit="station", leave=False) as bar:
        for k, x in enumerate(xs):
            lo, hi = span_of(float(x))
            st = _Station(float(x), lo, hi, heading_of(float(x)), heading_span, tolerance,
                          max_iterations)
            tracker.add(k, st, float(x - xs[k - 1]) if k else 0.0)
            bar.update()
    branches = tuple(SteadyStateBranch(label, y, theta) for label, y, theta in tracker.branches())
    return SteadyState(stations=xs, branches=branches, missing=tuple(tracker.missing),
                       evaluations=evaluate.count)


def steady_state_from_model(model: object, sensor: object, estimator: Callable,
                            stations: Sequence[float] | np.ndarray,
                            **options: object) -> SteadyState:
    """:func:`steady_state_trajectory` of a field model, sensor and estimator.

    Parameters
    ----------
    model : FieldModel
        Anything with ``image(sensor, poses) -> (..., m)`` and ``clearance(poses, radius)``.
    sensor : RingSensor
        Its ``radius`` (m) sizes the disc whose clearance is checked.
    estimator : Estimator
        ``images (..., m) -> (..., 2)``.
    stations : array_like, shape ``(K,)``
        Strictly increasing stations x (m).
    **options
        The keyword options of :func:`steady_state_trajectory` (``lateral_range`` is required).
    """
    radius = sensor.radius  # type: ignore[attr-defined]

    def estimates(poses: np.ndarray) -> np.ndarray:
        return estimator(model.image(sensor, poses))  # type: ignore[attr-defined]

    def gaps(poses: np.ndarray) -> np.ndarray:
        return model.clearance(poses, radius)  # type: ignore[attr-defined]

    return steady_state_trajectory(estimates, gaps, stations, **options)  # type: ignore[arg-type]


# --- the reference ------------------------------------------------------------------------------


def _segments(steady: SteadyState) -> tuple[np.ndarray, ...]:
    """Polyline segments of all branches.

    Returns start (S, 2), vector (S, 2), unit direction (S, 2), heading at the start (S,),
    heading change (S,), whether start/end are branch ends (S,).
    """
    starts, vectors, theta0, dtheta, open_start, open_end = [], [], [], [], [], []
    x = steady.stations
    for branch in steady.branches:
        valid = branch.valid
        for k in np.flatnonzero(valid):
            before = k > 0 and valid[k - 1]
            after = k + 1 < len(x) and valid[k + 1]
            p = (x[k], branch.y[k])
            if after:
                starts.append(p)
                vectors.append((x[k + 1] - x[k], branch.y[k + 1] - branch.y[k]))
                theta0.append(branch.theta[k])
                dtheta.append(wrap_angle(branch.theta[k + 1] - branch.theta[k]))
                open_start.append(not before)
                open_end.append(not (k + 2 < len(x) and valid[k + 2]))
            elif not before:  # an isolated point: a zero-length segment along θ_ss
                starts.append(p)
                vectors.append((0.0, 0.0))
                theta0.append(branch.theta[k])
                dtheta.append(0.0)
                open_start.append(True)
                open_end.append(True)
    if not starts:
        raise ParameterError("steady", "SteadyState without valid points",
                             "needs at least one steady-state point")
    start = np.array(starts, dtype=float)
    vector = np.array(vectors, dtype=float)
    theta0 = np.array(theta0, dtype=float)
    length = np.hypot(vector[:, 0], vector[:, 1])
    along = np.column_stack([np.cos(theta0), np.sin(theta0)])
    safe = np.where(length > 0.0, length, 1.0)[:, None]
    unit = np.where(length[:, None] > 0.0, vector / safe, along)
    return (start, vector, unit, theta0, np.array(dtheta, dtype=float),
            np.array(open_start), np.array(open_end))


@dataclass(frozen=True)
class SteadyStateReference(Reference):
    """Relative states measured against the nearest point of a :class:`SteadyState`.

    Each branch is a polyline through its points ``(x_k, y_k)``. A pose is projected onto the
    nearest segment over all branches (Euclidean in x, y); ``y`` is its signed offset to the
    left of that segment's direction (beyond a branch's first or last point, the offset from the
    extended end segment, as for a line; outside an interior corner, the signed distance to the
    corner), and ``θ = wrap(θ_pose − θ_ss)`` with θ_ss interpolated linearly along the segment.

    Parameters
    ----------
    steady : SteadyState
        At least one valid point.
    chunk : int, default 256
        Segments handled at once (bounds the memory, ``N × chunk`` per array).

    Notes
    -----
    ``turn_rate`` is the interface's default 0 (no feed-forward along curved branches).
    """

    steady: SteadyState
    chunk: int = 256
    _geometry: tuple[np.ndarray, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.steady, SteadyState):
            raise ParameterError("steady", self.steady, "must be a SteadyState")
        check_int_at_least("chunk", self.chunk, 1)
        object.__setattr__(self, "_geometry", _segments(self.steady))

    def states(self, poses: np.ndarray) -> np.ndarray:
        """Relative states ``(y, θ)`` (m, rad) of poses ``(..., 3)``, shape ``(..., 2)``.

        Poses with a NaN component give NaN states.

        Parameters
        ----------
        poses : array_like, shape ``(..., 3)``
            Inertial poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., 2)``
            Offset to the left of the nearest segment (m) and heading relative to the
            interpolated steady-state heading (rad).
        """
        try:
            poses = np.asarray(poses, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError("poses", poses, "must be an array of real numbers") from None
        if poses.ndim == 0 or poses.shape[-1] != 3:
            raise ParameterError("poses", f"array of shape {poses.shape}",
                                 "must have trailing dimension 3 (x, y, θ)")
        shape = poses.shape[:-1]
        flat = poses.reshape(-1, 3)
        start, vector, unit, theta0, dtheta, open_start, open_end = self._geometry
        n = len(flat)
        best = np.full(n, np.inf)
        lateral = np.full(n, np.nan)
        heading = np.full(n, np.nan)
        length2 = np.sum(vector**2, axis=1)
        point = flat[:, None, :2]
        for lo in range(0, len(start), self.chunk):
            s = slice(lo, lo + self.chunk)
            d = point - start[None, s]  # (n, c, 2)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(length2[s] > 0.0,
                             np.sum(d * vector[None, s], axis=-1) / length2[s], 0.0)
            t = np.clip(t, 0.0, 1.0)
            offset = d - t[..., None] * vector[None, s]
            distance2 = np.sum(offset**2, axis=-1)
            distance2 = np.where(np.isnan(distance2), np.inf, distance2)
            j = np.argmin(distance2, axis=1)
            rows = np.arange(n)
            dmin = distance2[rows, j]
            better = dmin < best
            if not np.any(better):
                continue
            seg = lo + j[better]
            off = offset[rows, j][better]
            tb = t[rows, j][better]
            cross = unit[seg, 0] * off[:, 1] - unit[seg, 1] * off[:, 0]
            corner = ((tb <= 0.0) & ~open_start[seg]) | ((tb >= 1.0) & ~open_end[seg])
            signed = np.where(corner, np.sign(cross) * np.sqrt(dmin[better]), cross)
            best[better] = dmin[better]
            lateral[better] = signed
            heading[better] = theta0[seg] + tb * dtheta[seg]
        theta = wrap_angle(flat[:, 2] - heading)
        result = np.stack([lateral, theta], axis=-1)
        result[np.any(np.isnan(flat), axis=1)] = np.nan
        return result.reshape(*shape, 2)

    @property
    def operating_point(self) -> Pose:
        """The first valid point of branch A."""
        branch = self.steady.branches[0]
        k = int(np.flatnonzero(branch.valid)[0])
        return Pose(float(self.steady.stations[k]), float(branch.y[k]), float(branch.theta[k]))
