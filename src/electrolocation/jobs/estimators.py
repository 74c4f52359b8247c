"""The estimator comparison: estimator × controller × sensor noise on identical seeded data.

:func:`run_estimator_study` runs a scenario's start poses (the tunnel's by default) once per
estimator kind, controller kind and noise level, with the same :class:`~electrolocation.noise.
SensorNoise` seed everywhere: every trajectory sees the same noise sequence reading by reading
whichever estimator runs. Per combination it reports the RMS and largest errors of ``ŷ`` and
``θ̂`` against the truth (whole run, and settled: after ``settle_after`` seconds), the settling
time (the text's bands, 5 mm and 2°, held to the end), collisions, and the wall-clock
microseconds per estimate (the estimator's own calls only, per trajectory).

:func:`dynamic_complex_margin` is the μ analysis of ``electrolocation robust`` (margin (a):
independent complex perturbations of C's elements, :mod:`.robust.margins`) for a dynamic
controller ``K(s)``; :func:`noise_to_heading` the stationary RMS heading (and lateral offset
and command) of the sampled loop driven by white estimate noise.
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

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
from ..noise import SensorNoise
from ..results.metrics import trajectory_metrics
from ..scenario import Scenario
from .robust import DesignedC, UncertaintyModel, fit_elements, significant_elements
from .robust.mu import mu_upper_bound

__all__ = [
    "CONTROLLER_KINDS",
    "NOISE_LEVELS",
    "STUDY_ESTIMATORS",
    "DynamicMargin",
    "EstimatorStudy",
    "StudyRow",
    "dynamic_complex_margin",
    "noise_to_heading",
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

    def reset(self, count: int) -> None:
        self.inner.reset(count)

    def estimate(self, images, *, dt, index, previous_commands):
        start = _time.perf_counter()
        out = self.inner.estimate(images, dt=dt, index=index,
                                  previous_commands=previous_commands)
        self.seconds += _time.perf_counter() - start
        self.estimates += len(index)
        return out


@dataclass(frozen=True)
class StudyRow:
    """One estimator × controller × noise combination.

    Parameters
    ----------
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
        Latest settling time of the trajectories, s (inf if one does not settle).
    settled, trajectories : int
        How many settled, of how many.
    collisions : int
        Trajectories that touched a wall.
    microseconds : float
        Wall-clock time per estimate (per trajectory and period), µs.
    """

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
    """

    scenario: str
    rows: tuple[StudyRow, ...]
    settle_after: float
    duration: float
    particles: int
    seed: int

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

        return {"scenario": self.scenario, "settle_after": self.settle_after,
                "duration": self.duration, "particles": self.particles, "seed": self.seed,
                "rows": [{k: clean(v) for k, v in asdict(r).items()} for r in self.rows]}

    def table(self) -> str:
        """A Markdown table (mm, degrees, seconds, µs).

        Returns
        -------
        str
        """
        head = ("| estimator | controller | noise (mV/sample) | RMS ŷ err (mm) | max ŷ err (mm) "
                "| RMS θ̂ err (°) | max θ̂ err (°) | settled RMS ŷ (mm) | settled RMS θ̂ (°) "
                "| settling (s) | settled | collisions | µs/estimate |")
        lines = [head, "|" + "---|" * 13]
        for r in self.rows:
            settle = f"{r.settling_time:.2f}" if np.isfinite(r.settling_time) else "—"
            lines.append(
                f"| {r.estimator} | {r.controller} | {1e3 * r.noise:g} | {1e3 * r.rms_y:.3g} | "
                f"{1e3 * r.max_y:.3g} | {np.degrees(r.rms_theta):.3g} | "
                f"{np.degrees(r.max_theta):.3g} | {1e3 * r.settled_rms_y:.3g} | "
                f"{np.degrees(r.settled_rms_theta):.3g} | {settle} | "
                f"{r.settled}/{r.trajectories} | {r.collisions} | {r.microseconds:.0f} |")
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
                        initial_poses: np.ndarray | None = None) -> EstimatorStudy:
    """Run every combination on the scenario's start poses (see the module notes).

    Parameters
    ----------
    scenario : Scenario
        An analytic, x-invariant scenario with a line reference (the tunnel).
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

    Returns
    -------
    EstimatorStudy
    """
    for kind in controllers:
        if kind not in CONTROLLER_KINDS:
            raise ParameterError("controllers", kind, f"must be one of {CONTROLLER_KINDS}")
    parts = assemble(scenario)
    dt = scenario.simulation.control_period
    duration = check_positive("duration", duration or scenario.simulation.duration)
    steps = control_steps(duration, dt)
    poses = np.asarray(initial_poses if initial_poses is not None
                       else scenario.simulation.initial_poses, dtype=float).reshape(-1, 3)
    speed = parts.vehicle.speed
    design_model = parts.design_model or parts.model
    for kind in estimators:
        if kind not in STUDY_ESTIMATORS:
            raise ParameterError("estimators", kind, f"must be one of {STUDY_ESTIMATORS}")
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

    made = {"static": parts.controller}
    if "hinf" in controllers:
        made["hinf"] = HinfController(hinf_design(speed))
    time = dt * np.arange(steps + 1)
    rows = []
    for level in noise_levels:
        noise = SensorNoise(noise=check_nonnegative("noise_levels", level), seed=seed)
        for kind in estimators:
            for controller_kind in controllers:
                estimator = _Timed(build(kind, noise.image_noise))
                navigator = Navigator(estimator, made[controller_kind], parts.vehicle)
                source = noise.source(poses.shape[0], parts.sensor.receptors, dt)
                world = SimulatedWorld(parts.model, parts.sensor, parts.vehicle, poses,
                                       noise=source)
                recording = drive(navigator, world, steps=steps, dt=dt, record_images=False)
                states = parts.reference.states(recording.poses)
                runs = recording.trajectories(time, states)
                error = recording.estimates - states
                error[..., 1] = np.angle(np.exp(1j * error[..., 1]))
                late = time >= settle_after
                metrics = trajectory_metrics(runs)
                settling = [m["settling_time"] for m in metrics]
                settled = [s for s in settling if s is not None]
                rows.append(StudyRow(
                    estimator=kind, controller=controller_kind, noise=float(level),
                    image_noise=noise.image_noise,
                    rms_y=_rms(error[..., 0]), max_y=_max(error[..., 0]),
                    rms_theta=_rms(error[..., 1]), max_theta=_max(error[..., 1]),
                    settled_rms_y=_rms(error[late, :, 0]),
                    settled_rms_theta=_rms(error[late, :, 1]),
                    settling_time=(max(settled) if len(settled) == len(settling)
                                   else float("inf")),
                    settled=len(settled), trajectories=len(settling),
                    collisions=int(np.sum(recording.collided)),
                    microseconds=1e6 * estimator.seconds / max(estimator.estimates, 1)))
    return EstimatorStudy(scenario=scenario.name, rows=tuple(rows),
                          settle_after=float(settle_after), duration=float(duration),
                          particles=int(particles), seed=int(seed))
