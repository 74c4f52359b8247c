"""The solver's validation cases: each computes a measured error and states its tolerance.

Used by ``tests/field/test_bem_validation.py`` (which asserts every case) and by
``benchmarks/validation_table.py`` (which writes the table of ``docs/solver.md``), so the
documented numbers are the tested ones. The references are independent of the solver: the
method-of-images models of :mod:`electrolocation.field.analytic`, the exact solutions of
:mod:`.exact`, the finite-element reference :mod:`electrolocation.field.fem`, and invariants.

Errors are maxima over receptors (or evaluation points) and poses, relative to the reference's
peak-to-peak variation over the receptors (images) or to its largest magnitude (2D fields).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...geometry import Pose
from ...materials import PRESETS, VACUUM_PERMITTIVITY, Material
from ...scene import builders, load_scene
from ...scene.scene import Scene
from ...sensor import RingSensor
from . import exact
from .model import BemModel

__all__ = ["CASES", "ValidationCase", "run_case"]

_SENSOR = RingSensor()
_UNIT_WATER = Material("water (σ = 1)", 1.0, 1.0)
# line or modal sources and evaluation points around a 5 cm inclusion at the origin
_SOURCES = np.array([[0.12, 0.03], [0.10, -0.05]])
_CURRENTS = np.array([1.0, -0.6])
_POINTS = np.array([[0.09, 0.0], [0.0, 0.10], [-0.08, -0.07], [0.20, 0.20], [0.07, 0.07]])


@dataclass(frozen=True)
class ValidationCase:
    """One row of the validation table.

    Parameters
    ----------
    name : str
        The row's label in the table (e.g. ``"tunnel, conducting plates"``).
    description : str
        What is compared with what.
    tolerance : float
        Largest acceptable error (relative, see ``metric``).
    error : float
        Measured error.
    metric : str
        How the error is measured.
    justification : str
        Why the tolerance is what it is.
    rate : float, optional
        Fitted convergence rate under panel refinement (``None`` if not a refinement study).
    min_rate : float, optional
        Smallest acceptable fitted rate.
    """

    name: str
    #: What is compared with what.
    description: str
    #: Largest acceptable error (relative, see :attr:`metric`).
    tolerance: float
    #: Measured error.
    error: float
    #: How the error is measured.
    metric: str
    #: Why the tolerance is what it is.
    justification: str
    #: Fitted convergence rate under panel refinement (``None`` if not a refinement study).
    rate: float | None = None
    #: Smallest acceptable fitted rate.
    min_rate: float | None = None

    @property
    def passed(self) -> bool:
        """Whether the error (and the rate, if any) meet the tolerance."""
        ok = self.error <= self.tolerance
        return ok and (self.min_rate is None or (self.rate is not None
                                                 and self.rate >= self.min_rate))


def _image_error(bem: np.ndarray, ref: np.ndarray) -> float:
    bem, ref = np.atleast_2d(bem), np.atleast_2d(ref)
    return float(np.max(np.max(np.abs(bem - ref), axis=-1) / np.ptp(np.real(ref), axis=-1)))


def _field_error(value: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(value - ref)) / np.max(np.abs(ref)))


def _fit_rate(sizes, errors) -> float:
    return float(np.polyfit(np.log(sizes), np.log(errors), 1)[0])


def _quiet(build: Callable[[], BemModel]) -> BemModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build()


# -- tunnels and walls (2.5d, the thesis' sensor) -------------------------------------------

_TUNNEL_POSES = Pose(np.array([0.0, 0.2, -0.3]), np.array([0.03, -0.05, 0.06]),
                     np.array([0.1, -0.4, 2.0]))
_WALL_POSES = Pose(np.array([0.0, 0.1, -0.2]), np.array([0.06, 0.09, 0.12]),
                   np.array([0.0, 0.7, -1.2]))


def _conducting_tunnel() -> ValidationCase:
    from ..analytic import Tunnel

    model = BemModel(load_scene("plates-tunnel"))
    error = _image_error(model.image(_SENSOR, _TUNNEL_POSES),
                         Tunnel(0.15).image(_SENSOR, _TUNNEL_POSES))
    return ValidationCase(
        "tunnel, conducting plates", "shipped `plates-tunnel` (3 m aluminium plates, 1 cm "
        "panels, 2.5d) vs analytic `Tunnel(0.15)`, 3 poses", 0.01, error,
        "max |ΔΦ| / p2p(Φ_ref)", "the issue's bound; the discretisation error is O(h²) (0.5 % "
        "measured at 5 mm) and the plates' ends are screened by the tunnel (e^{-πx/2a})",
    )


def _insulating_tunnel() -> ValidationCase:
    from ..analytic import Tunnel

    ref = Tunnel(0.15, boundary="insulator").image(_SENSOR, _TUNNEL_POSES)
    model = _quiet(lambda: BemModel(load_scene("insulating-tunnel")))  # thin: warns
    error = _image_error(model.image(_SENSOR, _TUNNEL_POSES), ref)
    return ValidationCase(
        "tunnel, insulating plates", "shipped `insulating-tunnel` (3 m PVC plates, κ ≈ 10⁻¹⁰, "
        "1 cm panels, 2.5d) vs analytic `Tunnel(0.15, boundary='insulator')`, 3 poses", 0.025,
        error, "max |ΔΦ| / p2p(Φ_ref)", "insulating walls do not screen: the finite plates "
        "leave a nearly receptor-independent offset that falls like 1/length (measured 1.9 % "
        "at 3 m, 0.8 % at 6 m for the first pose); the shape error is below 0.3 %",
    )


def _wall() -> ValidationCase:
    from ..analytic import Wall

    model = BemModel(load_scene("single-plate"))
    error = _image_error(model.image(_SENSOR, _WALL_POSES), Wall().image(_SENSOR, _WALL_POSES))
    return ValidationCase(
        "wall, one conducting plate", "shipped `single-plate` (3 m, face on y = 0) vs analytic "
        "`Wall()`, sensor 2.3–8.3 cm from it", 0.01, error, "max |ΔΦ| / p2p(Φ_ref)",
        "the issue's bound; the error grows as the sensor nears the plate (O((h/d)²))",
    )


def _depth_reference(pose: Pose, depth: float, orders: int = 4000) -> np.ndarray:
    """Grounded plane y = 0 in water of finite depth: images in the plane, then in z."""
    src = _SENSOR.electrode_positions(pose)
    rec = _SENSOR.receptor_positions(pose)
    image = src * np.array([1.0, -1.0])
    q = _SENSOR.electrode_currents
    levels = 2 * depth * np.arange(-orders, orders + 1)
    total = np.zeros(_SENSOR.receptors)
    d2 = np.sum((rec[:, None, :] - image[None, :, :]) ** 2, axis=-1)
    for dz in (levels, levels - depth):  # sensor at mid-depth: images at 2Hl and 2Hl − 2z_s
        total += np.sum(-q[None, :, None] / np.sqrt(d2[:, :, None] + dz**2), axis=(1, 2))
    return total / (4 * np.pi * PRESETS["water"].conductivity)


def _finite_depth() -> ValidationCase:
    depth = 0.3
    pose = Pose(0.0, 0.08, 0.3)
    model = BemModel(load_scene("single-plate"), depth=depth, min_distance=0.02)
    error = _image_error(model.image(_SENSOR, pose), _depth_reference(pose, depth))
    return ValidationCase(
        "finite depth 0.3 m", "single plate, insulating surface and floor, sensor at mid-depth "
        f"({model.rule.size} cosine modes) vs image series in the plate and in z", 0.01, error,
        "max |ΔΦ| / p2p(Φ_ref)", "as for the wall; the z image series is summed to 8,000 "
        "orders (truncation < 10⁻⁸)",
    )


# -- 2D inclusions with exact solutions, with refinement -------------------------------------

def _materials(contrast: complex) -> tuple[Material, Material, float]:
    """(obstacle, water, frequency) with γ_obstacle / γ_water = contrast.

    A complex contrast needs a permittivity: with Im κ > 0 the obstacle carries it, with
    Im κ < 0 the water does (γ_water = 1/κ against an obstacle of γ = 1).
    """
    if np.isinf(contrast):
        return Material("perfect conductor", 1e12), _UNIT_WATER, 0.0
    kappa = complex(contrast)
    if kappa.imag == 0:
        return Material("inclusion", kappa.real, 1.0), _UNIT_WATER, 0.0
    omega_eps0 = 2 * np.pi * VACUUM_PERMITTIVITY  # at 1 Hz
    if kappa.imag > 0:
        return (Material("inclusion", kappa.real, kappa.imag / omega_eps0),
                Material("water", 1.0, 1e-300), 1.0)
    water = 1.0 / kappa
    return (Material("inclusion", 1.0, 1e-300),
            Material("water", water.real, water.imag / omega_eps0), 1.0)


def _inclusion(obstacle_of: Callable[[Material], object], contrast: complex, wavenumber: float,
               reference: Callable[[complex], np.ndarray], label: str, description: str,
               tolerance: float = 0.005, sizes: tuple[float, ...] = (0.02, 0.01, 0.005),
               scale: str = "the 5 cm radius") -> ValidationCase:
    material, water, frequency = _materials(contrast)
    sizes = np.array(sizes)
    errors = []
    for size in sizes:
        scene = Scene((obstacle_of(material),), water, frequency)
        model = _quiet(lambda s=scene, h=size: BemModel(
            s, dimension="2d" if wavenumber == 0 else "2.5d", electrodes="monopole",
            panel_size=h))
        value = model.modal_potential(_SOURCES, _CURRENTS, _POINTS, wavenumber)
        errors.append(_field_error(value, reference(scene.water_admittivity)))
    fitted = ", ".join(f"{1e2 * h:g}" for h in sizes)
    return ValidationCase(
        label, description, tolerance, errors[1], "max |Δu| / max |u_ref| at 1 cm panels",
        f"O(h²) relative to {scale}, with a margin of about 2 over the measured constant; the "
        f"rate is fitted over h = {fitted} cm (theory 2; single steps vary between 1.5 and "
        "2.2 as panel quadratures switch with distance)", _fit_rate(sizes, errors), 1.7,
    )


def _disc(material):
    return builders.circle((0.0, 0.0), 0.05, material, "disc")


def _ellipse(material):
    return builders.ellipse((0.0, 0.0), (0.06, 0.03), material, "ellipse", angle=0.3)


def _inclusion_cases() -> list[ValidationCase]:
    cases = []
    for kappa, tag in ((5.0, "κ = 5"), (0.2 + 0.3j, "κ = 0.2 + 0.3i"), (np.inf, "floating "
                                                                          "conductor")):
        cases.append(_inclusion(
            _disc, kappa, 0.0,
            lambda g, k=kappa: exact.disc_image(_SOURCES, _CURRENTS, _POINTS, (0, 0), 0.05, k,
                                                 g),
            f"disc 2d, {tag}", f"disc r = 5 cm, two line sources, {tag}, vs the exact image "
            "(docs/physics.md); for a circle at k = 0 the discrete solution is exactly ∝ β, so "
            "the relative error is the same for every finite κ",
        ))
    for kappa, tag in ((4.0, "κ = 4"), (0.1 - 0.2j, "κ = 0.1 − 0.2i")):
        cases.append(_inclusion(
            _ellipse, kappa, 0.0,
            lambda g, k=kappa: exact.ellipse_image(_SOURCES, _CURRENTS, _POINTS, (0, 0),
                                                   (0.06, 0.03), 0.3, k, g),
            f"ellipse 2d, {tag}", f"ellipse 6 × 3 cm turned 0.3 rad, {tag}, vs the "
            "elliptic-coordinate series", tolerance=0.025, sizes=(0.02, 0.01, 0.005, 0.0025),
            scale="the 1.5 cm radius of curvature at the ends",
        ))
    for kappa, tag in ((3.0, "κ = 3"), (np.inf, "conductor")):
        cases.append(_inclusion(
            _disc, kappa, 10.0,
            lambda g, k=kappa: exact.disc_modal(_SOURCES, _CURRENTS, _POINTS, (0, 0), 0.05,
                                                k, 10.0, g),
            f"disc, mode k = 10/m, {tag}", f"one modified-Helmholtz mode (the 2.5d kernel), "
            f"{tag}, vs the Bessel-series solution",
        ))
    return cases


# -- cross-validation with the finite-element reference --------------------------------------

def _fem_case(scene_name: str, wavenumber: float, electrodes: str, pose: Pose,
              label: str) -> ValidationCase:
    from ...sensor import RingSensor
    from ..fem import FemReference
    from .electrodes import electrode_set

    scene = load_scene(scene_name)
    sensor = RingSensor()
    sources, currents = electrode_set(sensor, pose.reshape(1), electrodes)
    receptors = sensor.receptor_positions(pose)
    dimension = "2d" if wavenumber == 0 else "2.5d"
    bem = BemModel(scene, dimension=dimension, electrodes=electrodes, panel_size=0.005)
    value = bem.modal_potential(sources[0], currents, receptors, wavenumber)
    fem = FemReference(scene, h_min=0.002, grading=0.15).modal_potential(
        sources[0], currents, receptors, wavenumber)
    return ValidationCase(
        label, f"`{scene_name}`, {electrodes} electrodes, k = {wavenumber:g}/m: BEM (5 mm "
        "panels) vs FEM (P2, 2 mm at the sensor)", 0.01, _image_error(value, fem),
        "max |ΔΦ| / p2p(Φ_FEM)", "both O(h²), each measured below 0.3 % against exact "
        "solutions at these sizes; 1 % covers the sum",
    )


def _fem_cases() -> list[ValidationCase]:
    pose = Pose(0.0, 0.0, 0.3)
    return [
        _fem_case("two-cylinders", 0.0, "dipole", pose, "BEM–FEM two cylinders, 2d"),
        _fem_case("two-cylinders", 10.0, "ring", pose, "BEM–FEM two cylinders, mode k = 10"),
    ]


# -- invariants ------------------------------------------------------------------------------

def _reciprocity() -> ValidationCase:
    model = BemModel(load_scene("two-cylinders"), panel_size=0.005)
    a, b = np.array([[0.03, 0.02]]), np.array([[0.06, -0.02]])
    ab = model.potential(a, np.ones(1), b)[0]
    ba = model.potential(b, np.ones(1), a)[0]
    return ValidationCase(
        "reciprocity", "two cylinders (aluminium + wood, 2.5d): perturbation at b of a unit "
        "source at a vs at a of a unit source at b", 1e-3, float(abs(ab - ba) / abs(ab)),
        "|R_ab − R_ba| / |R_ab|", "collocation is not symmetric: the asymmetry is of the order "
        "of the discretisation error at 5 mm panels",
    )


def _mirror() -> ValidationCase:
    scene = Scene(
        (builders.circle((0.05, 0.12), 0.04, PRESETS["aluminium"], "cylinder"),
         builders.wall((-0.2, -0.1), (0.25, -0.16), 0.012, PRESETS["wood"], "board")),
        PRESETS["water"],
    )
    poses = Pose(np.array([0.0, 0.05]), np.array([0.02, 0.0]), np.array([0.4, -1.0]))
    mirrored = Pose(poses.x, -poses.y, -poses.theta)
    image = _quiet(lambda: BemModel(scene)).complex_image(_SENSOR, poses)
    other = _quiet(lambda: BemModel(scene.mirrored())).complex_image(_SENSOR, mirrored)
    flipped = other[..., (-np.arange(_SENSOR.receptors)) % _SENSOR.receptors]
    return ValidationCase(
        "mirror symmetry", "asymmetric scene and its mirror image in y: image at (x, −y, −θ) "
        "with receptors k ↔ −k", 1e-9, float(np.max(np.abs(image - flipped)) / np.ptp(
            image.real)), "max |ΔΦ| / p2p(Φ)", "the panels of the mirrored scene are the "
        "mirrored panels, so only rounding differs",
    )


def _floating() -> ValidationCase:
    from .electrodes import electrode_set

    scene = load_scene("two-cylinders")
    model = BemModel(scene, dimension="2d", electrodes="dipole", panel_size=0.005)
    sources, currents = electrode_set(_SENSOR, Pose(np.zeros(1), np.zeros(1), np.full(1, 0.3)),
                                      "dipole")
    angle = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.column_stack([0.02 * np.cos(angle), 0.12 + 0.02 * np.sin(angle)])
    # inside the floating conductor the total potential must be its constant potential
    perturbation = _perturbation_inside(model, sources[0], currents, ring)
    incident = -np.log(np.hypot(*(ring[:, None, :] - sources[0][None]).transpose(2, 0, 1))
                       ) @ currents / (2 * np.pi * scene.water_admittivity)
    total = perturbation + incident
    return ValidationCase(
        "floating conductor", "2d, dipole: total potential at 24 points inside the aluminium "
        "cylinder (floating, zero net current)", 1e-3,
        float(np.ptp(total.real) / np.ptp(incident.real)), "p2p(u) / p2p(u₀) inside",
        "the conductor is exactly equipotential; inside, the single layer converges like the "
        "rest of the field (O(h²))",
    )


def _perturbation_inside(model, sources, currents, points):
    from ._kernels import single_layer
    from .system import factorise, solve_density

    system = factorise(model.panels, 0.0)
    density = solve_density(model.panels, system, sources[None], currents)
    out = np.empty((1, len(points)), dtype=density.dtype)
    single_layer(np.ascontiguousarray(points[None]), model.panels.kernel_data, 0.0, density, out)
    return out[0] / model.water_admittivity


#: Case name → function computing it.
CASES: dict[str, Callable[[], ValidationCase | list[ValidationCase]]] = {
    "tunnel-conducting": _conducting_tunnel,
    "tunnel-insulating": _insulating_tunnel,
    "wall": _wall,
    "finite-depth": _finite_depth,
    "inclusions": _inclusion_cases,
    "fem": _fem_cases,
    "reciprocity": _reciprocity,
    "mirror": _mirror,
    "floating": _floating,
}


def run_case(name: str) -> list[ValidationCase]:
    """Compute one entry of :data:`CASES` (some give several rows).

    Parameters
    ----------
    name : str
        A key of :data:`CASES`.

    Returns
    -------
    list of ValidationCase
    """
    result = CASES[name]()
    return result if isinstance(result, list) else [result]
