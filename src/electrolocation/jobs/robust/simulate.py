"""Margin (d): nonlinear closed-loop simulations in tunnels of other widths, nominal design.

The estimator and gains designed for the nominal half-width ``a_m`` drive the unicycle (turn-rate
limit included) in analytic tunnels of other half-widths, sampled at the control period, exactly
as :class:`~electrolocation.navigate.ClosedLoop` runs any scenario. All widths run in **one
batch**: :class:`TunnelRow` places the tunnels side by side along x, ``spacing`` metres apart, so
one engine call advances every trajectory of every width together (a straight tunnel's image
does not depend on x, so each trajectory sees only its own tunnel).

Initial conditions are given per width as ``(fraction, heading)``: lateral offset
``fraction · (a − R)`` (``R`` the sensor radius, so the same fraction of the free space in every
tunnel) and heading in rad.

Each run ends in one of four outcomes (:data:`OUTCOMES`):

* ``"settled"`` — inside the tolerance band (lateral and heading) from some time to the end;
* ``"converging"`` — not settled, but still approaching: with the normalised error
  ``e(t) = max(|y|/tol_y, |θ|/tol_θ)``, its maximum over the last third of the run is below
  0.9 × its maximum over the third before (a slow loop that needs more time). This needs runs
  longer than about three half-periods of the slowest oscillation to be trustworthy;
* ``"not_converging"`` — neither: a limit cycle (typically the sampled loop chattering at the
  turn-rate limit) or growth;
* ``"collided"`` — the sensor disc touched a wall.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from ..._validation import as_finite_array, check_positive
from ...control.feedback import Gains, StaticFeedback
from ...errors import GeometryError, ParameterError
from ...field.base import FieldModel
from ...geometry import Pose, as_pose
from ...navigate import ClosedLoop, Trajectories, control_steps
from ...navigate.reference import LineReference
from ...results.metrics import trajectory_metrics
from ...sensor import RingSensor
from ...vehicle import Unicycle
from ...wfi import design
from .family import DesignedC, check_half_widths

__all__ = ["INITIAL_CONDITIONS", "OUTCOMES", "TunnelRow", "WidthSimulation", "simulate_widths"]

#: Possible outcomes of one run, in order of merit.
OUTCOMES = ("settled", "converging", "not_converging", "collided")

#: Default initial conditions: (fraction of the free half-width a − R, heading in rad).
INITIAL_CONDITIONS: tuple[tuple[float, float], ...] = (
    (0.5, 0.0), (0.8, 0.0), (0.0, 0.3), (0.4, 0.2),
)


@dataclass(frozen=True)
class TunnelRow:
    """Straight tunnels along x, the g-th centred on ``y = 0`` around ``x = g·spacing``.

    A :class:`~electrolocation.field.base.FieldModel`: a pose belongs to the tunnel whose band
    ``|x − g·spacing| < spacing/2`` contains it. Meant for batching runs in tunnels of several
    widths; a trajectory must stay within its band (the row is not a physical scene).

    Parameters
    ----------
    tunnels : sequence of FieldModel
        One model per band (straight tunnels invariant along x).
    spacing : float
        Distance between the bands' centres, m.
    """

    tunnels: tuple[FieldModel, ...]
    spacing: float = 1000.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "tunnels", tuple(self.tunnels))
        if not self.tunnels:
            raise ParameterError("tunnels", self.tunnels, "need at least one tunnel")
        object.__setattr__(self, "spacing", check_positive("spacing", self.spacing))

    def origin(self, band: int | np.ndarray) -> np.ndarray:
        """The x of the centre of band(s), m.

        Parameters
        ----------
        band : int or ndarray of int
            Band index(es) ``g``.

        Returns
        -------
        ndarray, shape of ``band``
            ``g · spacing``, m.
        """
        return np.asarray(band) * self.spacing

    def _split(self, poses: Pose | np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple]:
        pose = as_pose(poses)
        flat = pose.reshape(-1).as_array()
        band = np.rint(flat[:, 0] / self.spacing).astype(int)
        bad = (band < 0) | (band >= len(self.tunnels))
        if np.any(bad):
            raise GeometryError("poses", flat[bad][0].tolist(),
                                f"x lies outside the {len(self.tunnels)} tunnel band(s)")
        return flat, band, pose.shape

    def image(self, sensor: RingSensor, poses: Pose | np.ndarray) -> np.ndarray:
        """Electric image in volts, shape ``(..., m)``.

        Each pose is shifted into its band's tunnel (x less ``g · spacing``).

        Parameters
        ----------
        sensor : RingSensor
            The sensor.
        poses : Pose or array_like, shape ``(..., 3)``
            Poses (m, m, rad), each within one band.

        Returns
        -------
        ndarray, shape ``(..., m)``
            Image, V.

        Raises
        ------
        GeometryError
            If a pose lies outside every band.
        """
        flat, band, shape = self._split(poses)
        out = np.empty((flat.shape[0], sensor.receptors))
        for g in np.unique(band):
            rows = band == g
            local = flat[rows] - [self.origin(g), 0.0, 0.0]
            out[rows] = self.tunnels[g].image(sensor, local)
        return out.reshape(*shape, sensor.receptors)

    def clearance(self, poses: Pose | np.ndarray, radius: float) -> np.ndarray:
        """Gap between a disc of ``radius`` (m) and the nearer wall of its tunnel, ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Poses (m, m, rad), each within one band.
        radius : float
            Disc radius, m.

        Returns
        -------
        ndarray, shape ``(...)``
            Clearance, m.
        """
        flat, band, shape = self._split(poses)
        out = np.empty(flat.shape[0])
        for g in np.unique(band):
            rows = band == g
            local = flat[rows] - [self.origin(g), 0.0, 0.0]
            out[rows] = self.tunnels[g].clearance(local, radius)
        return out.reshape(shape)


@dataclass(frozen=True)
class WidthSimulation:
    """Closed-loop runs of the nominal design across tunnel widths.

    Parameters
    ----------
    half_widths : ndarray, shape ``(G,)``, m
        The tunnel half-widths.
    ratio : ndarray, shape ``(G,)``
        ``Δa/a_m``.
    initial_conditions : ndarray, shape ``(P, 2)``
        ``(fraction of a − R, heading rad)``, the same for every width.
    group : ndarray of int, shape ``(G·P,)``
        Width index of each trajectory.
    metrics : list of dict
        :func:`~electrolocation.navigate.trajectory_metrics` per trajectory (x relative to the
        tunnel's band).
    outcome : ndarray of str, shape ``(G, P)``
        One of :data:`OUTCOMES` per run.
    settling_time : ndarray, shape ``(G, P)``, s
        NaN where not settled.
    min_clearance : ndarray, shape ``(G, P)``, m
        Smallest clearance along each run.
    duration, control_period : float
        Simulated time per run and the control period, s.
    trajectories : Trajectories
        All runs (poses in the row's frame: x offset by ``g·spacing``).
    """

    half_widths: np.ndarray
    ratio: np.ndarray
    initial_conditions: np.ndarray
    group: np.ndarray
    metrics: list[dict]
    outcome: np.ndarray
    settling_time: np.ndarray
    min_clearance: np.ndarray
    duration: float
    control_period: float
    trajectories: Trajectories

    @property
    def settled(self) -> np.ndarray:
        """Runs that settled, shape ``(G, P)``."""
        return self.outcome == "settled"

    @property
    def converging(self) -> np.ndarray:
        """Runs that settled or are still approaching, shape ``(G, P)``."""
        return np.isin(self.outcome, ("settled", "converging"))

    @property
    def collided(self) -> np.ndarray:
        """Runs that hit a wall, shape ``(G, P)``."""
        return self.outcome == "collided"

    def fraction(self, outcome: str) -> np.ndarray:
        """Fraction of runs per width with ``outcome``, shape ``(G,)``.

        Parameters
        ----------
        outcome : str
            One of :data:`OUTCOMES`.

        Returns
        -------
        ndarray, shape ``(G,)``
            Fraction of the ``P`` runs at each width, in [0, 1].
        """
        if outcome not in OUTCOMES:
            raise ParameterError("outcome", outcome, f"must be one of {OUTCOMES}")
        return (self.outcome == outcome).mean(axis=1)

    @property
    def worst_settling_time(self) -> np.ndarray:
        """Largest settling time per width (s); NaN if any run did not settle, ``(G,)``."""
        out = np.max(self.settling_time, axis=1)
        return np.where(self.settled.all(axis=1), out, np.nan)

    def edges(self, nominal_half_width: float, criterion: str = "converging"
              ) -> dict[str, float | None]:
        """Where, walking out from the nominal width, some run first fails ``criterion``.

        Parameters
        ----------
        nominal_half_width : float
            ``a_m`` in m; the walk starts at the grid width nearest to it.
        criterion : {"converging", "settled"}
            Every run settled or still approaching, or every run settled.

        Returns
        -------
        dict
            ``lower_ok``/``upper_ok``: Δa/a_m of the last grid width on each side at which
            every run met the criterion; ``lower_failed``/``upper_failed``: of the first at
            which one did not (None when none failed on that side). All None on a side if the
            starting width itself failed.
        """
        if criterion not in ("converging", "settled"):
            raise ParameterError("criterion", criterion, "must be 'converging' or 'settled'")
        ok = (self.converging if criterion == "converging" else self.settled).all(axis=1)
        order = np.argsort(self.half_widths)
        start = int(np.argmin(np.abs(self.half_widths[order] - nominal_half_width)))
        out: dict[str, float | None] = {}
        for side, step in (("lower", -1), ("upper", 1)):
            last = failed = None
            if ok[order[start]]:
                k = start
                last = float(self.ratio[order[k]])
                while 0 <= k + step < order.size:
                    k += step
                    if not ok[order[k]]:
                        failed = float(self.ratio[order[k]])
                        break
                    last = float(self.ratio[order[k]])
            out[f"{side}_ok"] = last
            out[f"{side}_failed"] = failed
        return out


def _outcomes(runs: Trajectories, metrics: list[dict], lateral: float, heading: float
              ) -> np.ndarray:
    error = np.maximum(np.abs(runs.states[..., 0]) / lateral,
                       np.abs(runs.states[..., 1]) / heading)  # (T, N)
    samples = error.shape[0]
    early = error[samples // 3 : (2 * samples) // 3]
    late = error[(2 * samples) // 3 :]
    out = []
    for i, item in enumerate(metrics):
        if item["collided"]:
            out.append("collided")
        elif item["settling_time"] is not None:
            out.append("settled")
        elif late.shape[0] and early.shape[0] and (
                np.nanmax(late[:, i]) < 0.9 * np.nanmax(early[:, i])):
            out.append("converging")
        else:
            out.append("not_converging")
    return np.array(out)


def simulate_widths(
    world: DesignedC,
    nominal_half_width: float,
    half_widths: np.ndarray,
    speed: float,
    gains: Gains,
    *,
    control_period: float = 0.05,
    duration: float = 40.0,
    turn_rate_limit: float = np.pi / 2,
    initial_conditions: Sequence[tuple[float, float]] = INITIAL_CONDITIONS,
    lateral_tolerance: float = 5e-3,
    heading_tolerance: float = np.radians(2.0),
    progress: bool = False,
    model_factory: Callable[[float], FieldModel] | None = None,
) -> WidthSimulation:
    """Simulate the nominal design in tunnels of each half-width (one batched engine run).

    Parameters
    ----------
    world : DesignedC
        Sensor, harmonics and tunnel model; the estimator is Algorithm 1 on
        ``world.model_factory(nominal_half_width)``.
    nominal_half_width : float
        ``a_m`` in m.
    half_widths : array_like, shape ``(G,)``
        Tunnels to run in, m.
    speed : float
        U in m/s.
    gains : Gains
        The feedback gains.
    control_period : float, default 0.05
        s.
    duration : float, default 40
        s.
    turn_rate_limit : float, default π/2
        rad/s.
    initial_conditions : sequence of (float, float)
        ``(fraction of a − R, heading rad)``; fractions in ``(−1, 1)``.
    lateral_tolerance, heading_tolerance : float
        Settling band (m, rad).
    progress : bool
        Progress bar of the engine (shown only for runs over 2 s).
    model_factory : callable, optional
        Tunnels to run in (default ``world.model_factory``).
    """
    if not isinstance(world, DesignedC):
        raise ParameterError("world", world, "must be a DesignedC")
    sensor = world.sensor
    widths = check_half_widths(half_widths, sensor.radius)
    a_m = check_half_widths([nominal_half_width], sensor.radius, "nominal_half_width")[0]
    conditions = as_finite_array("initial_conditions", initial_conditions, last_dim=2)
    conditions = conditions.reshape(-1, 2)
    if np.any(np.abs(conditions[:, 0]) >= 1.0):
        raise ParameterError("initial_conditions", conditions.tolist(),
                             "lateral fractions must lie strictly between -1 and 1")
    factory = world.model_factory if model_factory is None else model_factory
    estimator = design(factory(float(a_m)), sensor, (0.0, 0.0, 0.0),
                       harmonics=world.harmonics).estimator("designed")
    vehicle = Unicycle(speed=speed, turn_rate_limit=turn_rate_limit)
    spacing = max(100.0, 4.0 * speed * check_positive("duration", duration))
    row = TunnelRow(tuple(factory(float(a)) for a in widths), spacing)
    group = np.repeat(np.arange(widths.size), conditions.shape[0])
    free = (widths - sensor.radius)[group]
    starts = np.column_stack([
        row.origin(group), np.tile(conditions[:, 0], widths.size) * free,
        np.tile(conditions[:, 1], widths.size),
    ])
    loop = ClosedLoop(model=row, sensor=sensor, estimator=estimator,
                      controller=StaticFeedback(gains), vehicle=vehicle,
                      reference=LineReference(), control_period=control_period)
    samples = control_steps(duration, control_period) + 1
    with tqdm(total=samples, desc="simulating widths", disable=not progress, delay=2.0,
              unit="step", leave=False) as bar:
        runs = loop.simulate(starts, duration, record_images=False, progress=bar.update)
    metrics = trajectory_metrics(runs, lateral_tolerance=lateral_tolerance,
                                 heading_tolerance=heading_tolerance)
    for item, g in zip(metrics, group, strict=True):
        item["initial_pose"][0] -= float(row.origin(g))
        item["half_width"] = float(widths[g])
    shape = (widths.size, conditions.shape[0])
    settling = np.array([np.nan if m["settling_time"] is None else m["settling_time"]
                         for m in metrics]).reshape(shape)
    outcome = _outcomes(runs, metrics, lateral_tolerance, heading_tolerance).reshape(shape)
    return WidthSimulation(
        half_widths=widths,
        ratio=widths / a_m - 1.0,
        initial_conditions=conditions,
        group=group,
        metrics=metrics,
        outcome=outcome,
        settling_time=settling,
        min_clearance=np.array([m["min_clearance"] for m in metrics]).reshape(shape),
        duration=float(duration),
        control_period=float(loop.control_period),
        trajectories=runs,
    )
