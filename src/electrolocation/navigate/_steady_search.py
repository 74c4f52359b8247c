"""The search behind :func:`~electrolocation.navigate.steady.steady_state_trajectory` (private).

At a station ``x`` the steady states are the poses ``(x, y, θ)`` with ``ŷ = θ̂ = 0``. They are
found in three ways, all batched over poses (one call of the estimates per iteration):

* **Secant** (:func:`_secant`, Algorithm 2 of §4.3.2): a per-component secant iteration on
  ``(y, θ)`` from a starting pose, the first step divided by a given slope (1 on a fresh start,
  the branch's last secant slope on a continued one), run until *both* ``|ŷ|`` and ``|θ̂|`` are
  within tolerance and stopped when an iterate leaves the station's bounds, reaches a pose
  within ``min_clearance`` of an obstacle (:class:`_Evaluator` refuses it unevaluated) or gives
  non-finite estimates.
* **Scan and bracketing** (:func:`_scan`): ``θ̂ = 0`` is solved for θ at each of a row of lateral
  positions (:meth:`_Station.headings`, bracketed Anderson–Björck false position); each sign
  change of ``ŷ(y, θ*(y))`` between neighbours is refined by the secant kept inside the bracket,
  failing that by :func:`scipy.optimize.brentq` with the inner θ solve (:func:`_refine`), which
  rejects poles (sign changes through ±∞ next to an obstacle).
* **Branch tracking** (:class:`_Tracker`): the roots of consecutive stations are linked into
  branches (:class:`_Track`): each branch alive at the previous station is continued by the
  secant; a scan runs where that fails (and at the first station, where none is alive, and
  every ``scan_every`` stations); scanned roots that are not duplicates join the nearest failed
  branch within the jump limit or start new branches; branches are finally sorted longest first
  and labelled ``"A"``, ``"B"``, … (:func:`_labels`).
"""

from __future__ import annotations

import string
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .._validation import as_finite_array, check_real
from ..errors import ParameterError

#: ``poses (N, 3) -> (N, 2)`` estimates ``(ŷ, θ̂)`` in (m, rad), or ``poses (N, 3) -> (N,)`` gaps.
PoseFunction = Callable[[np.ndarray], np.ndarray]

# Status codes of the batched secant iteration.
_RUNNING, _CONVERGED, _MAX_ITERATIONS, _LEFT_RANGE, _INADMISSIBLE, _NONFINITE = range(6)


class _Evaluator:
    """Counts evaluated poses and refuses (without evaluating) poses too close to obstacles."""

    def __init__(self, estimates: PoseFunction, clearance: PoseFunction,
                 min_clearance: float) -> None:
        self._estimates = estimates
        self._clearance = clearance
        self._min_clearance = min_clearance
        self.count = 0

    def __call__(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Estimates ``(n, 2)`` (NaN where refused), admissibility ``(n,)``, of poses ``(n, 3)``."""
        n = len(poses)
        gap = np.asarray(self._clearance(poses), dtype=float)
        if gap.shape != (n,):
            raise ParameterError(
                "clearance", f"result of shape {gap.shape}",
                f"must return one gap (m) per pose, shape ({n},)",
            )
        admissible = ~np.isnan(gap) & (gap > self._min_clearance)
        values = np.full((n, 2), np.nan)
        if np.any(admissible):
            estimated = np.asarray(self._estimates(poses[admissible]), dtype=float)
            count = int(np.count_nonzero(admissible))
            if estimated.shape != (count, 2):
                raise ParameterError(
                    "estimates", f"result of shape {estimated.shape}",
                    f"must return (ŷ, θ̂) per pose, shape ({count}, 2)",
                )
            values[admissible] = estimated
            self.count += count
        return values, admissible


class _Found(Exception):
    """Raised from inside brentq's function when a root within tolerance is reached."""

    def __init__(self, y: float, theta: float) -> None:
        super().__init__()
        self.y = y
        self.theta = theta


class _Abort(Exception):
    """Raised from inside brentq's function when θ̂ = 0 cannot be solved at some y."""


def _secant(evaluate: _Evaluator, x: float, start: np.ndarray, solve: tuple[int, ...],
            lower: np.ndarray, upper: np.ndarray, tolerance: float, max_iterations: int,
            slope: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Algorithm 2's per-component secant iteration, batched over starting points.

    ``start``, ``lower``, ``upper`` are ``(n, 2)`` in (m, rad); the components in ``solve`` (0: y,
    1: θ) are updated and must all reach ``|estimate| ≤ tolerance``. The first step divides by
    ``slope`` (``(n, len(solve))``, default 1: ``z₁ = z₀ − q̂₀``); later steps use the secant slope
    of the last two iterates (the last usable slope where that is 0/0). Returns the final ``z``
    and estimates ``(n, 2)``, the last slopes ``(n, len(solve))`` and a status code ``(n,)``.
    """
    z = np.array(start, dtype=float)
    n = len(z)
    comp = list(solve)
    estimates = np.full((n, 2), np.nan)
    status = np.full(n, _RUNNING)
    slope = np.ones((n, len(comp))) if slope is None else np.array(slope, dtype=float)
    z_prev = np.full((n, len(comp)), np.nan)
    r_prev = np.full((n, len(comp)), np.nan)
    for iteration in range(max_iterations + 1):
        run = np.flatnonzero(status == _RUNNING)
        if run.size == 0:
            break
        poses = np.column_stack([np.full(run.size, x), z[run, 0], z[run, 1]])
        values, admissible = evaluate(poses)
        estimates[run] = values
        finite = admissible & np.all(np.isfinite(values), axis=1)
        status[run[~admissible]] = _INADMISSIBLE
        status[run[admissible & ~finite]] = _NONFINITE
        done = finite & np.all(np.abs(values[:, comp]) <= tolerance, axis=1)
        status[run[done]] = _CONVERGED
        going = finite & ~done
        idx = run[going]
        if iteration == max_iterations:
            status[idx] = _MAX_ITERATIONS
            break
        zc = z[idx][:, comp]
        rc = values[going][:, comp]
        if iteration > 0:
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = (rc - r_prev[idx]) / (zc - z_prev[idx])
            usable = np.isfinite(secant) & (secant != 0.0)
            current = slope[idx]
            current[usable] = secant[usable]
            slope[idx] = current
        z_prev[idx] = zc
        r_prev[idx] = rc
        step = zc - rc / slope[idx]
        inside = np.all(
            np.isfinite(step) & (step >= lower[idx][:, comp]) & (step <= upper[idx][:, comp]),
            axis=1,
        )
        moved = z[idx]
        moved[:, comp] = step
        z[idx] = moved
        status[idx[~inside]] = _LEFT_RANGE
    return z, estimates, slope, status


@dataclass(frozen=True)
class _Station:
    """What one station's search works with (not public)."""

    x: float
    lo: float
    hi: float
    heading: float
    span: float
    tolerance: float
    max_iterations: int

    def continue_from(self, evaluate: _Evaluator, start: np.ndarray,
                      slope: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """Algorithm 2 (both components) from ``start (n, 2)`` within the station's bounds."""
        n = len(start)
        lower = np.tile([self.lo, self.heading - self.span], (n, 1))
        upper = np.tile([self.hi, self.heading + self.span], (n, 1))
        return _secant(evaluate, self.x, start, (0, 1), lower, upper, self.tolerance,
                       self.max_iterations, slope)

    def headings(self, evaluate: _Evaluator, ys: np.ndarray,
                 guess: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """Solve ``θ̂(y, θ) = 0`` for θ in ``heading ± span`` at each of ``ys (n,)``.

        The bracket ``[heading − span, guess]`` or ``[guess, heading + span]`` that shows a sign
        change is refined by the Anderson–Björck false-position method (batched). Returns θ
        ``(n,)``, the estimates there ``(n, 2)``, the last secant slope ``dθ̂/dθ`` ``(n,)`` and a
        status ``(n,)`` (``_CONVERGED``, ``_INADMISSIBLE``, ``_LEFT_RANGE`` for no sign change,
        ``_NONFINITE`` or ``_MAX_ITERATIONS``).
        """
        n = len(ys)
        tol = self.tolerance
        a, b = self.heading - self.span, self.heading + self.span
        guess = np.full(n, self.heading) if guess is None else np.clip(guess, a, b)
        thetas = np.concatenate([guess, np.full(n, a), np.full(n, b)])
        values, admissible = evaluate(
            np.column_stack([np.full(3 * n, self.x), np.tile(ys, 3), thetas]))
        q = values[:n].copy()
        f0, fa, fb = values[:n, 1], values[n:2 * n, 1], values[2 * n:, 1]
        theta = guess.copy()
        slope = np.full(n, np.nan)
        status = np.full(n, _RUNNING)
        status[~admissible[:n]] = _INADMISSIBLE
        finite = np.isfinite(f0) & np.isfinite(fa) & np.isfinite(fb)
        status[(status == _RUNNING) & ~finite] = _NONFINITE
        status[(status == _RUNNING) & (np.abs(f0) <= tol) & np.all(np.isfinite(q), axis=1)] = \
            _CONVERGED
        low = np.sign(fa) != np.sign(f0)
        high = np.sign(fb) != np.sign(f0)
        with np.errstate(divide="ignore", invalid="ignore"):
            root_low = guess - f0 * (guess - a) / (f0 - fa)
            root_high = guess - f0 * (guess - b) / (f0 - fb)
        use_high = high & ~(low & (np.abs(root_low - guess) <= np.abs(root_high - guess)))
        x0 = np.where(use_high, b, a)
        g0 = np.where(use_high, fb, fa)
        x1, g1 = guess.copy(), f0.copy()
        status[(status == _RUNNING) & ~low & ~high] = _LEFT_RANGE
        # Anderson–Björck: (x0, g0) and (x1, g1) bracket the root; x1 is the latest iterate.
        for _ in range(self.max_iterations):
            run = np.flatnonzero(status == _RUNNING)
            if run.size == 0:
                break
            with np.errstate(divide="ignore", invalid="ignore"):
                x2 = x1[run] - g1[run] * (x1[run] - x0[run]) / (g1[run] - g0[run])
            x2 = np.where(np.isfinite(x2), x2, 0.5 * (x0[run] + x1[run]))
            values, admissible = evaluate(
                np.column_stack([np.full(run.size, self.x), ys[run], x2]))
            g2 = values[:, 1]
            bad = ~admissible | ~np.all(np.isfinite(values), axis=1)
            status[run[bad]] = _NONFINITE
            with np.errstate(divide="ignore", invalid="ignore"):
                slope[run] = (g2 - g1[run]) / (x2 - x1[run])
            theta[run] = x2
            q[run] = values
            status[run[~bad & (np.abs(g2) <= tol)]] = _CONVERGED
            flip = g2 * g1[run] < 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                factor = 1.0 - g2 / g1[run]
            factor = np.where(factor > 0.0, factor, 0.5)
            x0[run] = np.where(flip, x1[run], x0[run])
            g0[run] = np.where(flip, g1[run], g0[run] * factor)
            x1[run], g1[run] = x2, g2
        status[status == _RUNNING] = _MAX_ITERATIONS
        return theta, q, slope, status


def _refine(evaluate: _Evaluator, st: _Station, a: float, b: float,
            theta_a: float, theta_b: float) -> tuple[float, float] | None:
    """Brentq on ``ŷ(y, θ*(y))`` over ``[a, b]``; None if the sign change is no root (a pole)."""

    def inner(y: float) -> tuple[float, np.ndarray]:
        guess = theta_a + (theta_b - theta_a) * (y - a) / (b - a)
        theta, q, _, status = st.headings(evaluate, np.array([y]), np.array([guess]))
        if status[0] != _CONVERGED:
            raise _Abort
        return float(theta[0]), q[0]

    def lateral(y: float) -> float:
        theta, q = inner(y)
        if abs(q[0]) <= st.tolerance:
            raise _Found(y, theta)
        return float(q[0])

    try:
        y = brentq(lateral, a, b, xtol=1e-9 * (st.hi - st.lo), maxiter=100)
        theta, q = inner(y)
    except _Found as found:
        return found.y, found.theta
    except (_Abort, RuntimeError, ValueError):
        return None
    if np.all(np.abs(q) <= 10.0 * st.tolerance):
        return float(y), theta
    return None


def _scan(evaluate: _Evaluator, st: _Station, count: int) -> tuple[list[tuple], str]:
    """Roots ``(y, θ, slopes (2,))`` found by scanning ``count`` lateral positions.

    Returns the roots sorted by y, and the reason when there are none.
    """
    span = f"[{st.lo:.4g}, {st.hi:.4g}] m"
    ys = np.linspace(st.lo, st.hi, count)
    theta, q, theta_slope, status = st.headings(evaluate, ys)
    if np.all(status == _INADMISSIBLE):
        return [], f"every scanned pose across {span} is within min_clearance of an obstacle"
    usable = status == _CONVERGED
    if not np.any(usable):
        return [], (
            f"θ̂ = 0 has no solution within {st.span:.3g} rad of heading {st.heading:.3g} rad "
            f"at any admissible y across {span}"
        )
    g = q[:, 0]
    direct = usable & (np.abs(g) <= st.tolerance)
    roots = [(float(ys[i]), float(theta[i]), None) for i in np.flatnonzero(direct)]
    pairs = [
        i for i in range(count - 1)
        if usable[i] and usable[i + 1] and not direct[i] and not direct[i + 1]
        and np.sign(g[i]) != np.sign(g[i + 1])
    ]
    rejected = []
    if pairs:
        i = np.array(pairs)
        j = i + 1
        dy = ys[j] - ys[i]
        slope_y = (g[j] - g[i]) / dy
        w = -g[i] / (g[j] - g[i])
        start = np.column_stack([ys[i] + w * dy, theta[i] + w * (theta[j] - theta[i])])
        slope_theta = np.where(np.isfinite(theta_slope[i]) & (theta_slope[i] != 0.0),
                               theta_slope[i], 1.0)
        slopes = np.column_stack([slope_y, slope_theta])
        lower = np.column_stack([ys[i], np.full(len(i), st.heading - st.span)])
        upper = np.column_stack([ys[j], np.full(len(i), st.heading + st.span)])
        z, _, slopes, status2 = _secant(evaluate, st.x, start, (0, 1), lower, upper,
                                        st.tolerance, st.max_iterations, slopes)
        for n, (lo_index, hi_index) in enumerate(zip(i, j, strict=True)):
            if status2[n] == _CONVERGED:
                roots.append((float(z[n, 0]), float(z[n, 1]), slopes[n]))
                continue
            root = _refine(evaluate, st, ys[lo_index], ys[hi_index], theta[lo_index],
                           theta[hi_index])
            if root is None:
                rejected.append(0.5 * (ys[lo_index] + ys[hi_index]))
            else:
                roots.append((*root, None))
    roots.sort(key=lambda root: root[0])
    if roots:
        return roots, ""
    if rejected:
        where = ", ".join(f"{y:.4g}" for y in rejected)
        return [], (
            f"sign change(s) of ŷ near y = {where} m rejected: |ŷ| or |θ̂| stays above "
            f"10·tolerance there (a pole next to an obstacle, or θ̂ = 0 unsolvable)"
        )
    return [], f"no sign change of ŷ across {span}"


def _range_function(lateral_range: object) -> Callable[[float], tuple[float, float]]:
    def check(values: object) -> tuple[float, float]:
        array = as_finite_array("lateral_range", values)
        if array.shape != (2,) or not array[0] < array[1]:
            raise ParameterError("lateral_range", values,
                                 "must be (y_lo, y_hi) with y_lo < y_hi (m)")
        return float(array[0]), float(array[1])

    if callable(lateral_range):
        return lambda x: check(lateral_range(x))
    fixed = check(lateral_range)
    return lambda x: fixed


def _heading_function(heading: object) -> Callable[[float], float]:
    if callable(heading):
        return lambda x: check_real("heading", heading(x))
    fixed = check_real("heading", heading)
    return lambda x: fixed


@dataclass
class _Track:
    """A branch under construction."""

    y: np.ndarray
    theta: np.ndarray
    last: int = -1
    active: bool = True
    slope: np.ndarray | None = None

    def add(self, k: int, y: float, theta: float, slope: np.ndarray | None) -> None:
        self.y[k] = y
        self.theta[k] = theta
        self.last = k
        self.slope = slope


def _labels(count: int) -> list[str]:
    letters = string.ascii_uppercase
    labels = []
    for i in range(count):
        name = ""
        i += 1
        while i:
            i, rest = divmod(i - 1, 26)
            name = letters[rest] + name
        labels.append(name)
    return labels



class _Tracker:
    """Links the roots of consecutive stations into branches (step 3 of the search).

    Feed the stations in order with :meth:`add`; :attr:`missing` collects the stations where no
    steady state was found, :meth:`branches` gives the labelled branches, longest first.
    """

    def __init__(self, evaluate: _Evaluator, count: int, scan: int, max_jump: float | None,
                 scan_every: int) -> None:
        self.evaluate = evaluate
        self.count = count
        self.scan = scan
        self.max_jump = max_jump
        self.scan_every = scan_every
        self.tracks: list[_Track] = []
        self.missing: list[tuple[float, str]] = []

    def add(self, k: int, st: _Station, dx: float) -> None:
        """Station ``k`` (``dx`` m after the previous one, 0 for the first)."""
        evaluate, scan_every = self.evaluate, self.scan_every
        lo, hi = st.lo, st.hi
        spacing = (hi - lo) / (self.scan - 1)
        jump = self.max_jump if self.max_jump is not None else 2.0 * spacing + dx
        duplicate = 0.25 * spacing
        alive = [track for track in self.tracks if track.active]
        # entries: (y, θ, last secant slopes or None, branch or None)
        kept: list[tuple[float, float, np.ndarray | None, _Track | None]] = []
        failed: list[_Track] = []
        need_scan = not alive or k == 0 or (scan_every > 0 and k % scan_every == 0)

        if alive:
            start = np.array([[t.y[t.last], t.theta[t.last]] for t in alive])
            slopes = np.array([np.ones(2) if t.slope is None else t.slope for t in alive])
            z, _, slopes, status = st.continue_from(evaluate, start, slopes)
            order = np.argsort(np.abs(z[:, 0] - start[:, 0]))
            for i in order:  # closest continuations first, so duplicates drop the farther one
                track = alive[i]
                y, theta = float(z[i, 0]), float(z[i, 1])
                ok = status[i] == _CONVERGED and abs(y - start[i, 0]) <= jump
                if ok and all(abs(y - other[0]) > duplicate for other in kept):
                    kept.append((y, theta, slopes[i], track))
                else:
                    failed.append(track)
            need_scan = need_scan or bool(failed)
        else:
            middle = np.array([[0.5 * (lo + hi), st.heading]])
            z, _, slopes, status = st.continue_from(evaluate, middle)
            if status[0] == _CONVERGED:
                kept.append((float(z[0, 0]), float(z[0, 1]), slopes[0], None))

        reason = ""
        if need_scan:
            roots, reason = _scan(evaluate, st, self.scan)
            for y, theta, slope in roots:
                if all(abs(y - other[0]) > duplicate for other in kept):
                    kept.append((y, theta, slope, None))

        _link(kept, failed, jump)
        for track in alive:
            track.active = False
        for y, theta, slope, track in kept:
            if track is None:
                track = _Track(np.full(self.count, np.nan), np.full(self.count, np.nan))
                self.tracks.append(track)
            track.add(k, y, theta, slope)
            track.active = True
        if not kept:
            self.missing.append((st.x, reason or "the continuation failed and the scan found "
                                                 "no root"))

    def branches(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """``(label, y, θ)`` of every branch, longest first (then by first station and y)."""
        tracks = sorted(self.tracks, key=lambda t: (-int(np.count_nonzero(np.isfinite(t.y))),
                                                    int(np.argmax(np.isfinite(t.y))),
                                                    float(t.y[np.isfinite(t.y)][0])))
        return [(label, track.y, track.theta)
                for label, track in zip(_labels(len(tracks)), tracks, strict=True)]


def _link(kept: list[tuple], failed: list[_Track], jump: float) -> None:
    """Give roots without a branch (in place) the nearest failed branch within ``jump``."""
    loose = [i for i, entry in enumerate(kept) if entry[3] is None]
    pairs = sorted(
        (abs(kept[i][0] - t.y[t.last]), i, j)
        for i in loose for j, t in enumerate(failed)
    )
    taken_roots: set[int] = set()
    taken_tracks: set[int] = set()
    for distance, i, j in pairs:
        if distance > jump or i in taken_roots or j in taken_tracks:
            continue
        kept[i] = (*kept[i][:3], failed[j])
        taken_roots.add(i)
        taken_tracks.add(j)
