"""The estimator comparison: estimator × controller × sensor noise on identical seeded data.

:func:`run_estimator_study` runs a scenario's start poses once per estimator kind, controller
kind and noise level, with the same :class:`~electrolocation.noise.SensorNoise` seed
everywhere: every trajectory sees the same noise sequence reading by reading whichever
estimator runs. Per combination it reports the RMS and largest errors of ``ŷ`` and ``θ̂``
against the truth (whole run, and settled: after ``settle_after`` seconds), the settling time
(the text's bands, 5 mm and 2°, held to the end), collisions, how many reached the finish line,
the smallest clearance, and the wall-clock microseconds per estimate (the estimator's own calls
only, per trajectory). Where the scenario has no steady state (an obstacle field, reference
``"none"``) the errors and settling are undefined (NaN) and only collisions, finishes and
clearances compare the estimators.

All combinations run as **one batch** through :func:`~electrolocation.navigate.drive`: each
combination owns a block of the world's trajectories, with its own estimator, controller and
noise source, so the field model is asked for every combination's images in one call per
period (a boundary-element scene costs several times less per pose in large batches).

:data:`STUDY_CASES` names the built-in cases — the tunnel, a corridor and a field — and
:func:`run_estimator_cases` runs several.

:func:`dynamic_complex_margin` is the μ analysis of ``electrolocation robust`` (margin (a):
independent complex perturbations of C's elements, :mod:`.robust.margins`) for a dynamic
controller ``K(s)``; :func:`noise_to_heading` the stationary RMS heading (and lateral offset
and command) of the sampled loop driven by white estimate noise.
"""

from __future__ import annotations

import copy
import time as _time
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import linalg, optimize

import control

from .._validation import check_nonnegative, check_positive
from ..assembly import assemble
from ..control.feedback import Gains, plant
from ..control.hinf import HinfController, HinfDesign, hinf_design
from ..errors import ParameterError
from ..estimation import ESTIMATOR_KINDS, ImageMap, make_estimator
from ..estimation.scaled import ScaledUnscentedKalman, scaled_ukf
from ..navigate import Navigator, SimulatedWorld, StaticEstimator, control_steps, drive
from ..noise import NoiseSource, SensorNoise
from ..results.metrics import trajectory_metrics
from ..results.summary import warning_summary
from ..scenario import Scenario, load_scenario
from .robust import DesignedC, UncertaintyModel, fit_elements, significant_elements
from .robust.mu import mu_upper_bound

__all__ = [
    "CONTROLLER_KINDS",
    "NOISE_LEVELS",
    "STUDY_CASES",
    "STUDY_ESTIMATORS",
    "DynamicMargin",
    "EstimatorStudy",
    "StudyCase",
    "StudyRow",
    "dynamic_complex_margin",
    "noise_to_heading",
    "run_estimator_cases",
    "run_estimator_study",
    "width_uncertainty_model",
]

#: Controller kinds compared.
CONTROLLER_KINDS = ("static", "hinf")

#: Estimators the study runs: the ``[estimator] kind`` values, and ``"ukf-scale"`` (the UKF
#: carrying the tunnel's half-width, ``estimator.scale = true``).
STUDY_ESTIMATORS = (*ESTIMATOR_KINDS, "ukf-scale")

#: White noise per sample of the raw waveform, V (0, 0.1, 0.3, 1 and 3 mV).
NOISE_LEVELS = (0.0, 1e-4, 3e-4, 1e-3, 3e-3)


@dataclass(frozen=True)
class StudyCase:
    """A built-in case of the comparison: a scenario and how much of it the study runs.

    Parameters
    ----------
    scenario : str
        Built-in scenario name.
    starts : tuple of int, optional
        Which of its initial poses (indices; default: all).
    description : str
        What the case is, for tables.
    """

    scenario: str
    starts: tuple[int, ...] | None = None
    description: str = ""

    def load(self, overrides: Sequence[str] = ()) -> Scenario:
        """The case's scenario with ``overrides`` (``section.key=value``) applied.

        Parameters
        ----------
        overrides : sequence of str
            Applied after the case's own selection of starts.

        Returns
        -------
        Scenario
        """
        scenario = load_scenario(self.scenario, list(overrides) or None)
        if self.starts is None or any(o.startswith("simulation.initial_poses")
                                      for o in overrides):
            return scenario
        poses = scenario.simulation.initial_poses
        chosen = [poses[i] for i in self.starts if i < len(poses)]
        updated = scenario.model_copy(update={
            "simulation": scenario.simulation.model_copy(update={"initial_poses": chosen})})
        return type(scenario).model_validate(updated.model_dump())


#: The cases of ``electrolocation study estimators``. The tunnel is analytic and runs all seven
#: starts; the corridor and the field are the tank's boundary-element scenes (the rig's sensor
#: and speed, the estimator designed on the 0.30 m tunnel like the tunnel case), slow enough
#: (about 150 and 70 vehicle-steps per second in large batches, on one core) that two starts
#: each — a lateral and an angular offset — are run.
STUDY_CASES = {
    "tunnel": StudyCase("tunnel", None, "0.30 m conducting tunnel (analytic), 7 starts"),
    "corridor": StudyCase("tank-corridor-conductive", (0, 3),
                          "the tank's corridor of steel cylinders (BEM), starts 0 and 3"),
    "field": StudyCase("tank-field-conductive-wfi", (0, 3),
                       "the tank's field of steel cylinders (BEM), starts 0 and 3"),
}


def _as_system(controller: Gains | control.StateSpace | HinfDesign) -> control.StateSpace:
    """The map ``q̂ → u`` (1 output, 2 inputs) of a controller, as a state-space system."""
    if isinstance(controller, Gains):
        return control.ss([], [], [], controller.as_array()[None, :])
    if isinstance(controller, HinfDesign):
        return -controller.controller
    if isinstance(controller, control.StateSpace):
        return controller
    raise ParameterError("controller", type(controller).__name__,
                         "must be Gains, a HinfDesign or a StateSpace q̂ → u")


def width_uncertainty_model(half_widths: Sequence[float], nominal_half_width: float, *,
                            source: DesignedC | None = None) -> UncertaintyModel:
    """The uncertainty model of ``electrolocation robust`` (power-law fits of C's elements).

    Parameters
    ----------
    half_widths : sequence of float
        Half-widths to fit over, m (at least 4).
    nominal_half_width : float
        ``a_m``, m.
    source : DesignedC, optional
        C(a) (default: Algorithm 1 in the analytic tunnel).

    Returns
    -------
    UncertaintyModel
    """
    source = source or DesignedC()
    widths = np.asarray(half_widths, dtype=float)
    matrices = source.matrices(widths)
    nominal = source.matrix(check_positive("nominal_half_width", nominal_half_width))
    elements = significant_elements(np.concatenate([matrices, nominal[None]]), source.row_names)
    fits = fit_elements(widths, matrices, source.row_names, elements=elements)
    return UncertaintyModel(nominal, elements, np.array([f.fit.exponent for f in fits]),
                            nominal_half_width)


@dataclass(frozen=True)
class DynamicMargin:
    """μ margin (a) of a dynamic controller.

    Parameters
    ----------
    mu_peak : float
        Peak over frequency of the μ upper bound.
    peak_frequency : float
        Where, rad/s.
    margin : float
        ``1 / mu_peak``: the largest ``|Δa/a_m|`` with guaranteed stability.
    frequencies : ndarray, shape ``(F,)``
        Grid, rad/s.
    mu : ndarray, shape ``(F,)``
        μ upper bound on it.
    """

    mu_peak: float
    peak_frequency: float
    margin: float
    frequencies: np.ndarray
    mu: np.ndarray


def dynamic_complex_margin(speed: float, controller: Gains | control.StateSpace | HinfDesign,
                           model: UncertaintyModel, *, frequencies: np.ndarray | None = None
                           ) -> DynamicMargin:
    """Margin (a) of :mod:`.robust.margins` for ``u = K(s) q̂``.

    With ``q̂ = x + C_m† R w``, ``z = L x`` and ``x = P(s) u``, ``P = (sI − A)⁻¹ B``:
    ``M(s) = L (I − P K)⁻¹ P · K(s) C_m† R``, the static case's
    :func:`~.robust.uncertainty.interconnection` with ``K`` now a transfer function.

    Parameters
    ----------
    speed : float
        U, m/s.
    controller : Gains, HinfDesign or control.StateSpace
        The map ``q̂ → u``.
    model : UncertaintyModel
        From :func:`width_uncertainty_model`.
    frequencies : array_like, optional
        Grid, rad/s (default 481 points from 10⁻³ to 10³).

    Returns
    -------
    DynamicMargin

    Raises
    ------
    ParameterError
        If the nominal loop is unstable.
    """
    speed = check_positive("speed", speed)
    K = _as_system(controller)
    loop = control.feedback(plant(speed), K, sign=1)
    if np.any(np.real(loop.poles()) >= 0.0):
        raise ParameterError("controller", "K(s)", "the nominal loop is unstable")
    m_sys = control.ss([], [], [], model.left) * loop * K * control.ss(
        [], [], [], model.pseudo_inverse @ model.right)
    grid = (np.logspace(-3.0, 3.0, 481) if frequencies is None
            else np.sort(np.asarray(frequencies, dtype=float).ravel()))
    n = len(model.elements)

    def mu_at(omega: float) -> float:
        return mu_upper_bound(np.asarray(m_sys(1j * omega)).reshape(n, n)).value

    values = np.array([mu_at(w) for w in grid])
    best = int(np.argmax(values))
    peak, peak_omega = float(values[best]), float(grid[best])
    if 0 < best < grid.size - 1:
        result = optimize.minimize_scalar(
            lambda log_w: -mu_at(float(np.exp(log_w))),
            bounds=(np.log(grid[best - 1]), np.log(grid[best + 1])), method="bounded",
            options={"xatol": 1e-9})
        if -result.fun > peak:
            peak, peak_omega = float(-result.fun), float(np.exp(result.x))
    return DynamicMargin(mu_peak=peak, peak_frequency=peak_omega,
                         margin=1.0 / peak if peak > 0 else float("inf"),
                         frequencies=grid, mu=values)


def noise_to_heading(speed: float, controller: Gains | HinfDesign, dt: float,
                     lateral_noise: float, heading_noise: float) -> dict[str, float]:
    """Stationary RMS of the sampled loop driven by white estimate noise.

    The plant sampled with a zero-order hold at ``dt``, the controller as the navigator runs
    it (static gains, or the H∞ controller's Tustin realisation), and ``q̂ = q + n`` with ``n``
    white per sample, ``cov n = diag(σ_y², σ_θ²)``; the stationary covariance solves the
    discrete Lyapunov equation ``Σ = F Σ Fᵀ + G N Gᵀ``.

    Parameters
    ----------
    speed : float
        U, m/s.
    controller : Gains or HinfDesign
        The controller.
    dt : float
        Control period, s.
    lateral_noise, heading_noise : float
        ``σ_y`` (m) and ``σ_θ`` (rad) per estimate.

    Returns
    -------
    dict
        ``heading`` (rad), ``lateral`` (m) and ``command`` (rad/s) RMS.
    """
    dt = check_positive("dt", dt)
    noise = np.diag([check_nonnegative("lateral_noise", lateral_noise) ** 2,
                     check_nonnegative("heading_noise", heading_noise) ** 2])
    sampled = control.c2d(plant(check_positive("speed", speed)), dt, "zoh")
    Phi, Gam = np.asarray(sampled.A), np.asarray(sampled.B)
    if isinstance(controller, Gains):
        Ak, Bk, Ck = np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0))
        Dk = controller.as_array()[None, :]
    elif isinstance(controller, HinfDesign):
        Ak, Bk, Ck, Dk = HinfController(controller).realisation(dt)
        Bk, Dk = -Bk, -Dk  # the controller is fed −q̂
    else:
        raise ParameterError("controller", type(controller).__name__,
                             "must be Gains or a HinfDesign")
    nk = Ak.shape[0]
    F = np.block([[Phi + Gam @ Dk, Gam @ Ck], [Bk, Ak]]) if nk else Phi + Gam @ Dk
    G = np.vstack([Gam @ Dk, Bk]) if nk else Gam @ Dk
    if np.max(np.abs(np.linalg.eigvals(F))) >= 1.0:
        raise ParameterError("controller", "sampled loop", "is unstable at this period")
    sigma = linalg.solve_discrete_lyapunov(F, G @ noise @ G.T)
    out = np.hstack([Dk, Ck]) if nk else Dk  # u = [D C] [q; x] + D n
    command = out @ sigma @ out.T + Dk @ noise @ Dk.T
    return {"heading": float(np.sqrt(sigma[1, 1])), "lateral": float(np.sqrt(sigma[0, 0])),
            "command": float(np.sqrt(command[0, 0]))}


class _Timed:
    """An estimator proxy that adds up the wall-clock time of its ``estimate`` calls."""

    def __init__(self, estimator) -> None:
        self.inner = estimator
        self.seconds = 0.0
        self.estimates = 0
        self.receptors = getattr(estimator, "receptors", None)

    @property
    def covariance(self):
        return getattr(self.inner, "covariance", None)

    @property
    def uncertainty(self):
        return getattr(self.inner, "uncertainty", None)

    def reset(self, count: int) -> None:
        self.inner.reset(count)

    def estimate(self, images, *, dt, index, previous_commands):
        start = _time.perf_counter()
        out = self.inner.estimate(images, dt=dt, index=index,
                                  previous_commands=previous_commands)
        self.seconds += _time.perf_counter() - start
        self.estimates += len(index)
        return out


class _Blocks:
    """Estimators (or controllers) of several combinations stepped as one batch.

    Block ``b`` owns the world's trajectories ``b·n … b·n + n − 1`` and sees them as its own
    ``0 … n − 1``, so each member runs exactly as it would alone.
    """

    def __init__(self, members: Sequence, size: int) -> None:
        self.members = list(members)
        self.size = size
        self.receptors = getattr(self.members[0], "receptors", None)

    def reset(self, count: int) -> None:
        if count != self.size * len(self.members):
            raise ParameterError("count", count, f"must be {self.size} × {len(self.members)}")
        for member in self.members:
            member.reset(self.size)

    def _split(self, index: np.ndarray):
        block = index // self.size
        for b in np.unique(block):
            rows = np.flatnonzero(block == b)
            yield self.members[int(b)], rows, index[rows] - b * self.size

    def estimate(self, images, *, dt, index, previous_commands):
        out = np.empty((index.size, 2))
        for member, rows, local in self._split(index):
            out[rows] = member.estimate(images[rows], dt=dt, index=local,
                                        previous_commands=previous_commands[rows])
        return out

    def command(self, estimates, *, dt, index):
        out = np.empty(index.size)
        for member, rows, local in self._split(index):
            out[rows] = member.command(estimates[rows], dt=dt, index=local)
        return out


class _BlockNoise:
    """One noise source per block (:class:`_Blocks`): block ``b`` draws what it would alone."""

    def __init__(self, sources: Sequence[NoiseSource], size: int) -> None:
        self.sources = list(sources)
        self.size = size

    def apply(self, images: np.ndarray, index: np.ndarray) -> np.ndarray:
        out = np.empty_like(np.asarray(images, dtype=float))
        block = index // self.size
        for b in np.unique(block):
            rows = np.flatnonzero(block == b)
            out[rows] = self.sources[int(b)].apply(images[rows], index[rows] - b * self.size)
        return out


@dataclass(frozen=True)
class StudyRow:
    """One estimator × controller × noise combination.

    Parameters
    ----------
    case : str
        The case (a :data:`STUDY_CASES` name, or the scenario's name).
    estimator, controller : str
        The kinds.
    noise : float
        White noise per sample, V RMS.
    image_noise : float
        The resulting noise per image value, V RMS.
    rms_y, max_y : float
        RMS and largest ``|ŷ − y|`` over every sample, m.
    rms_theta, max_theta : float
        RMS and largest ``|θ̂ − θ|``, rad.
    settled_rms_y, settled_rms_theta : float
        RMS errors after ``settle_after``, m and rad.
    settling_time : float
        Latest settling time of the trajectories, s (inf if one does not settle; NaN without
        a steady state).
    settled, trajectories : int
        How many settled, of how many.
    collisions : int
        Trajectories that touched a wall.
    microseconds : float
        Wall-clock time per estimate (per trajectory and period), µs.
    finished : int
        Trajectories that reached the finish line (0 without one).
    min_clearance : float
        Smallest clearance of any trajectory, m.
    """

    case: str
    estimator: str
    controller: str
    noise: float
    image_noise: float
    rms_y: float
    max_y: float
    rms_theta: float
    max_theta: float
    settled_rms_y: float
    settled_rms_theta: float
    settling_time: float
    settled: int
    trajectories: int
    collisions: int
    microseconds: float
    finished: int = 0
    min_clearance: float = float("nan")


@dataclass(frozen=True)
class EstimatorStudy:
    """All rows of a study and how it was run.

    Parameters
    ----------
    scenario : str
        Scenario name.
    rows : tuple of StudyRow
        One per combination.
    settle_after : float
        Start of the "settled" window, s.
    duration : float
        Simulated time per run, s.
    particles : int
        Particle count of the particle filter.
    seed : int
        Noise seed.
    case : str, optional
        The case's name (default: the scenario's).
    finish_x : float, optional
        The scenario's finish line, m.
    steady_state : bool, default True
        Whether the scenario has a steady state (else the errors are undefined).
    seconds : float, default NaN
        Wall-clock time of the whole case (assembly included), s.
    warnings : tuple of dict
        The warnings raised, grouped (:func:`~electrolocation.results.warning_summary`).
    """

    scenario: str
    rows: tuple[StudyRow, ...]
    settle_after: float
    duration: float
    particles: int
    seed: int
    case: str = ""
    finish_x: float | None = None
    steady_state: bool = True
    seconds: float = float("nan")
    warnings: tuple[dict, ...] = field(default_factory=tuple)

    def as_dict(self) -> dict:
        """JSON-ready dictionary (non-finite numbers as None).

        Returns
        -------
        dict
        """
        def clean(value):
            if isinstance(value, float) and not np.isfinite(value):
                return None
            return value

        return {"case": self.case or self.scenario, "scenario": self.scenario,
                "settle_after": self.settle_after, "duration": self.duration,
                "particles": self.particles, "seed": self.seed,
                "finish_x": self.finish_x, "steady_state": self.steady_state,
                "seconds": clean(self.seconds), "warnings": list(self.warnings),
                "rows": [{k: clean(v) for k, v in asdict(r).items()} for r in self.rows]}

    def table(self) -> str:
        """A Markdown table (mm, degrees, seconds, µs); "—" where a value is undefined.

        Returns
        -------
        str
        """
        def number(value: float, scale: float = 1.0) -> str:
            return f"{scale * value:.3g}" if np.isfinite(value) else "—"

        head = ("| estimator | controller | noise (mV/sample) | RMS ŷ err (mm) | max ŷ err (mm) "
                "| RMS θ̂ err (°) | max θ̂ err (°) | settled RMS ŷ (mm) | settled RMS θ̂ (°) "
                "| settling (s) | settled | collisions | finished | min clearance (mm) "
                "| µs/estimate |")
        lines = [head, "|" + "---|" * 15]
        degrees = float(np.degrees(1.0))
        for r in self.rows:
            settle = f"{r.settling_time:.2f}" if np.isfinite(r.settling_time) else "—"
            settled = f"{r.settled}/{r.trajectories}" if self.steady_state else "—"
            finished = (f"{r.finished}/{r.trajectories}" if self.finish_x is not None
                        else "—")
            lines.append(
                f"| {r.estimator} | {r.controller} | {1e3 * r.noise:g} | "
                f"{number(r.rms_y, 1e3)} | {number(r.max_y, 1e3)} | "
                f"{number(r.rms_theta, degrees)} | {number(r.max_theta, degrees)} | "
                f"{number(r.settled_rms_y, 1e3)} | {number(r.settled_rms_theta, degrees)} | "
                f"{settle} | {settled} | {r.collisions} | {finished} | "
                f"{number(r.min_clearance, 1e3)} | {r.microseconds:.0f} |")
        return "\n".join(lines)


def _rms(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(values**2))) if values.size else float("nan")


def _max(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(np.max(np.abs(values))) if values.size else float("nan")


def run_estimator_study(scenario: Scenario, *,
                        estimators: Sequence[str] = ESTIMATOR_KINDS,
                        controllers: Sequence[str] = CONTROLLER_KINDS,
                        noise_levels: Sequence[float] = NOISE_LEVELS,
                        duration: float | None = None, settle_after: float = 10.0,
                        particles: int = 256, seed: int = 0,
                        initial_poses: np.ndarray | None = None,
                        case: str | None = None) -> EstimatorStudy:
    """Run every combination on the scenario's start poses (see the module notes).

    Parameters
    ----------
    scenario : Scenario
        A scenario whose estimator is designed on an analytic, x-invariant model (a tunnel:
        the model-based estimators tabulate it): the tunnel itself, or a scene (a corridor,
        a field) with ``[estimator.design]``.
    estimators : sequence of str
        Kinds (:data:`STUDY_ESTIMATORS`; ``"ukf-scale"`` needs a tunnel design).
    controllers : sequence of str
        ``"static"`` (the scenario's gains) and/or ``"hinf"`` (:func:`hinf_design`).
    noise_levels : sequence of float
        White noise per sample, V (:class:`~electrolocation.noise.SensorNoise` ``noise``).
    duration : float, optional
        Simulated time, s (default: the scenario's).
    settle_after : float, default 10
        The settled window starts here, s.
    particles : int, default 256
        Particle count of the particle filter.
    seed : int, default 0
        Seed of the noise and of the particle filter.
    initial_poses : ndarray, shape ``(N, 3)``, optional
        Start poses (default: the scenario's).
    case : str, optional
        The case's name in the rows and tables (default: the scenario's name).

    Returns
    -------
    EstimatorStudy
    """
    for kind in controllers:
        if kind not in CONTROLLER_KINDS:
            raise ParameterError("controllers", kind, f"must be one of {CONTROLLER_KINDS}")
    for kind in estimators:
        if kind not in STUDY_ESTIMATORS:
            raise ParameterError("estimators", kind, f"must be one of {STUDY_ESTIMATORS}")
    levels = [check_nonnegative("noise_levels", level) for level in noise_levels]
    if not (estimators and controllers and levels):
        raise ParameterError("estimators/controllers/noise_levels", "empty",
                             "name at least one of each")
    started = _time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rows = _run_blocks(scenario, list(estimators), list(controllers), levels,
                           duration=duration, settle_after=settle_after, particles=particles,
                           seed=seed, initial_poses=initial_poses, case=case)
    sim = scenario.simulation
    return EstimatorStudy(
        scenario=scenario.name, rows=tuple(rows), settle_after=float(settle_after),
        duration=float(duration or sim.duration), particles=int(particles), seed=int(seed),
        case=case or scenario.name, finish_x=sim.finish_x,
        steady_state=scenario.reference.kind != "none",
        seconds=_time.perf_counter() - started, warnings=tuple(warning_summary(caught)))


def _run_blocks(scenario: Scenario, estimators: list[str], controllers: list[str],
                levels: list[float], *, duration: float | None, settle_after: float,
                particles: int, seed: int, initial_poses: np.ndarray | None,
                case: str | None) -> list[StudyRow]:
    """Every combination as one block of one batched drive; one row per block."""
    parts = assemble(scenario)
    dt = scenario.simulation.control_period
    duration = check_positive("duration", duration or scenario.simulation.duration)
    steps = control_steps(duration, dt)
    poses = np.asarray(initial_poses if initial_poses is not None
                       else scenario.simulation.initial_poses, dtype=float).reshape(-1, 3)
    speed = parts.vehicle.speed
    design_model = parts.design_model or parts.model
    image_map = None
    if any(kind in ("nonlinear", "ukf", "particle") for kind in estimators):
        image_map = ImageMap(design_model, parts.sensor, parts.design.operating_point)
    scaled = {}

    def build(kind: str, sigma: float):
        if kind == "wfi":
            return StaticEstimator(parts.estimator)
        if kind == "ukf-scale":
            if "family" not in scaled:  # the image maps over widths, built once
                scaled["family"] = scaled_ukf(design_model, parts.sensor, speed=speed,
                                              operating_point=parts.design.operating_point
                                              ).image_map
            return ScaledUnscentedKalman(scaled["family"], speed,
                                         design_half_width=design_model.half_width,
                                         measurement_noise=sigma)
        return make_estimator(kind, parts.estimator, speed=speed, image_map=image_map,
                              measurement_noise=sigma, particles=particles, seed=seed)

    design = hinf_design(speed) if "hinf" in controllers else None

    def controller(kind: str):
        # every block its own controller (the H∞ one and an integral carry state)
        return copy.deepcopy(parts.controller) if kind == "static" else HinfController(design)

    combinations = [(level, kind, controller_kind) for level in levels
                    for kind in estimators for controller_kind in controllers]
    n = poses.shape[0]
    m = parts.sensor.receptors
    timed = [_Timed(build(kind, SensorNoise(noise=level, seed=seed).image_noise))
             for level, kind, _ in combinations]
    navigator = Navigator(_Blocks(timed, n),
                          _Blocks([controller(c) for _, _, c in combinations], n),
                          parts.vehicle)
    # the same seed for every block: each combination sees the same noise, reading by reading
    noise = _BlockNoise([SensorNoise(noise=level, seed=seed).source(n, m, dt)
                         for level, _, _ in combinations], n)
    world = SimulatedWorld(parts.model, parts.sensor, parts.vehicle,
                           np.tile(poses, (len(combinations), 1)), noise=noise)
    recording = drive(navigator, world, steps=steps, dt=dt,
                      finish_x=scenario.simulation.finish_x, record_images=False)
    time = dt * np.arange(steps + 1)
    states = parts.reference.states(recording.poses)
    everything = recording.trajectories(time, states)
    error = recording.estimates - states
    error[..., 1] = np.angle(np.exp(1j * error[..., 1]))
    late = time >= settle_after
    defined = scenario.reference.kind != "none"
    rows = []
    for b, (level, kind, controller_kind) in enumerate(combinations):
        block = slice(b * n, (b + 1) * n)
        runs = everything.select(block)
        metrics = trajectory_metrics(runs)
        settling = [entry["settling_time"] for entry in metrics]
        settled = [value for value in settling if value is not None]
        if not defined:
            settling_time = float("nan")
        elif len(settled) == len(settling):
            settling_time = max(settled)
        else:
            settling_time = float("inf")
        e = error[:, block]
        rows.append(StudyRow(
            case=case or scenario.name, estimator=kind, controller=controller_kind,
            noise=float(level), image_noise=SensorNoise(noise=level).image_noise,
            rms_y=_rms(e[..., 0]), max_y=_max(e[..., 0]),
            rms_theta=_rms(e[..., 1]), max_theta=_max(e[..., 1]),
            settled_rms_y=_rms(e[late, :, 0]), settled_rms_theta=_rms(e[late, :, 1]),
            settling_time=settling_time, settled=len(settled) if defined else 0,
            trajectories=n, collisions=int(np.sum(runs.collided)),
            microseconds=1e6 * timed[b].seconds / max(timed[b].estimates, 1),
            finished=int(np.sum(runs.finished)),
            min_clearance=_min(runs.clearance)))
    return rows


def _min(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(np.min(values)) if values.size else float("nan")


def run_estimator_cases(cases: Sequence[str] = tuple(STUDY_CASES), *,
                        overrides: Sequence[str] = (), **options) -> list[EstimatorStudy]:
    """:func:`run_estimator_study` for several built-in cases, one study each.

    Parameters
    ----------
    cases : sequence of str
        Names of :data:`STUDY_CASES` (default: the tunnel, the corridor and the field).
    overrides : sequence of str
        ``section.key=value`` applied to every case's scenario.
    **options
        Passed on to :func:`run_estimator_study` (``estimators``, ``controllers``,
        ``noise_levels``, ``duration``, ``settle_after``, ``particles``, ``seed``).

    Returns
    -------
    list of EstimatorStudy
        In the order of ``cases``.

    Raises
    ------
    UnknownNameError
        For a case that is not in :data:`STUDY_CASES`.
    """
    from .._validation import closest
    from ..errors import UnknownNameError

    for name in cases:
        if name not in STUDY_CASES:
            raise UnknownNameError("cases", name, sorted(STUDY_CASES),
                                   closest(name, STUDY_CASES))
    return [run_estimator_study(STUDY_CASES[name].load(overrides), case=name, **options)
            for name in cases]
