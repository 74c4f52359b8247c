"""Wide-field integration (WFI) of electric images into relative states (§3.1–3.2).

The pipeline of Algorithm 1, for any field model with ``image(sensor, poses)`` and any operating
point:

1. a Fourier basis ``a₀, a₁, b₁, …, a_n, b_n`` sampled at the receptor angles
   (:class:`FourierBasis`), and the WFI outputs ``v_i = Σ_k Φ(γ_k) F_i(γ_k) δγ`` with
   ``δγ = 2π/m`` (the discrete inner product of §3.1);
2. linearisation ``v(q) ≈ v(q₀) + C (q − q₀)`` about the operating point with the five-point
   central difference of Eq. 3.2, giving ``C`` (Eq. 3.3) and its pseudo-inverse ``C†``
   (Eq. 3.4);
3. state-extraction functions ``Σ_i C†_ji F_i`` (Eq. 3.5), so that the estimator is one matrix
   product over a batch of images: ``q̂ = W (Φ − Φ₀)``.

The relative states ``q = (y, θ)`` are a displacement to the **left** of the operating pose
(perpendicular to its heading, metres) and a heading offset (radians, counter-clockwise). At the
centre of a tunnel they are the lateral offset and the heading; on the circle of a wall-following
task they are the inward offset and the heading relative to the tangent.

The constant ``v(q₀)`` is kept and subtracted (``Φ₀`` in the estimator), which matters when the
operating point is not a symmetric one (wall following); at the centre of a tunnel ``C† v(q₀)``
vanishes to rounding.

Extraction functions (:meth:`Design.estimator`):

* ``"designed"`` — the locally optimal functions of Eq. 3.5 (Figure 3.1);
* ``"sinusoidal"`` — the approximations of §3.2: ``sin γ`` for y and ``sin 2γ`` for θ; for a
  design on absolute-valued images (``rectify=True``) those of §3.6.2, ``sin γ`` and ``sin 4γ``;
* ``"mixed"`` — the mixed-conductivity strategy of §3.6.2: absolute-valued images with
  ``sin γ`` and ``sin 4γ`` (requires a design with ``rectify=True``).

Non-designed functions ``g`` are scaled so that the estimate is exact to first order: with the
image Jacobian ``J = ∂Φ/∂q`` at the operating point, ``W = (g J)⁻¹ g``. The designed functions
satisfy this by construction (``C† C = I``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_choice, check_int_at_least, check_positive
from .errors import DesignError, ParameterError
from .field.base import FieldModel
from .geometry import Pose, as_pose
from .sensor import RingSensor

__all__ = [
    "EXTRACTIONS",
    "STATE_NAMES",
    "Design",
    "Estimator",
    "FourierBasis",
    "design",
    "relative_poses",
]

#: Names of the relative states, in order.
STATE_NAMES = ("y", "theta")

#: Valid extraction-function choices.
EXTRACTIONS = ("designed", "sinusoidal", "mixed")

# Five-point central difference: f'(0) ≈ Σ w_s f(s h) / h.
_STENCIL = np.array([-2.0, -1.0, 1.0, 2.0])
_WEIGHTS = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0


@dataclass(frozen=True)
class FourierBasis:
    """Fourier basis functions sampled at the receptor angles.

    Parameters
    ----------
    receptors : int
        Number of receptors ``m``.
    harmonics : int
        Highest order ``n`` (``1 ≤ n < m/2``: ``sin(m/2 · γ_k)`` vanishes at every receptor).
    """

    receptors: int
    harmonics: int

    def __post_init__(self) -> None:
        check_int_at_least("receptors", self.receptors, 3)
        check_int_at_least("harmonics", self.harmonics, 1)
        if 2 * self.harmonics >= self.receptors:
            raise ParameterError(
                "harmonics",
                self.harmonics,
                f"must be below m/2 = {self.receptors / 2:g} for m = {self.receptors} receptors "
                "(higher harmonics alias at the receptor angles)",
            )

    @property
    def names(self) -> tuple[str, ...]:
        """``("a0", "a1", "b1", …, "an", "bn")``."""
        names = ["a0"]
        for order in range(1, self.harmonics + 1):
            names += [f"a{order}", f"b{order}"]
        return tuple(names)

    @property
    def gamma(self) -> np.ndarray:
        """Receptor angles, shape ``(m,)``, rad."""
        return 2.0 * np.pi * np.arange(self.receptors) / self.receptors

    @property
    def delta_gamma(self) -> float:
        """Angular spacing ``δγ = 2π/m`` of the discrete inner product (rad)."""
        return 2.0 * np.pi / self.receptors

    @property
    def functions(self) -> np.ndarray:
        """Basis functions at the receptors, shape ``(2n + 1, m)``; ``a₀`` is the constant 1."""
        gamma = self.gamma
        rows = [np.ones_like(gamma)]
        for order in range(1, self.harmonics + 1):
            rows += [np.cos(order * gamma), np.sin(order * gamma)]
        return np.array(rows)

    def outputs(self, images: np.ndarray) -> np.ndarray:
        """WFI outputs ``v_i = Σ_k Φ_k F_i(γ_k) δγ``; images ``(..., m)`` → ``(..., 2n + 1)``.

        Parameters
        ----------
        images : array_like, shape ``(..., m)``
            Electric images, V.

        Returns
        -------
        ndarray, shape ``(..., 2n + 1)``
            The outputs ``a₀, a₁, b₁, …, a_n, b_n``, V·rad.
        """
        return np.asarray(images) @ self.functions.T * self.delta_gamma


def relative_poses(operating_point: Pose, states: np.ndarray) -> Pose:
    """Poses displaced from ``operating_point`` by relative states.

    Parameters
    ----------
    operating_point : Pose
        Scalar operating pose ``(x₀, y₀, θ₀)``.
    states : array_like, shape ``(..., 2)``
        ``(y, θ)``: displacement to the left of the operating heading (m) and heading offset (rad).

    Returns
    -------
    Pose
        Batch shape ``(...)``.
    """
    states = np.asarray(states, dtype=float)
    lateral, heading = states[..., 0], states[..., 1]
    theta0 = operating_point.theta
    return Pose(
        operating_point.x - lateral * np.sin(theta0),
        operating_point.y + lateral * np.cos(theta0),
        theta0 + heading,
    )


@dataclass(frozen=True)
class Estimator:
    """Linear relative-state estimator ``q̂ = W (r(Φ) − r(Φ₀))``.

    ``r`` is the identity, or the absolute value when ``rectify`` is set (§3.6.2).

    Parameters
    ----------
    weights : ndarray, shape ``(2, m)``
        State-extraction functions already multiplied by ``δγ`` (row 0: y in m/V,
        row 1: θ in rad/V).
    reference : ndarray, shape ``(m,)``
        The (rectified) image at the operating point, V.
    rectify : bool
        Apply the absolute value to images before the inner product.
    kind : str
        Which extraction functions these are (for reports).
    """

    weights: np.ndarray
    reference: np.ndarray
    rectify: bool = False
    kind: str = "designed"

    @property
    def receptors(self) -> int:
        """Number of receptors the estimator expects."""
        return self.weights.shape[1]

    def __call__(self, images: np.ndarray) -> np.ndarray:
        """Estimate relative states from images ``(..., m)``; returns ``(..., 2)`` (m, rad)."""
        images = np.asarray(images, dtype=float)
        if images.ndim == 0 or images.shape[-1] != self.receptors:
            raise ParameterError(
                "images",
                f"array of shape {images.shape}",
                f"must have {self.receptors} values per image (one per receptor)",
            )
        if not np.all(np.isfinite(images)):
            bad = np.argwhere(~np.isfinite(images))[0]
            raise ParameterError(
                "images", f"array of shape {images.shape}",
                f"contains NaN or infinite values (first at {tuple(int(i) for i in bad)})",
            )
        if self.rectify:
            images = np.abs(images)
        return (images - self.reference) @ self.weights.T


@dataclass(frozen=True)
class Design:
    """The result of Algorithm 1 at one operating point.

    Parameters
    ----------
    basis : FourierBasis
        The Fourier basis at the receptor angles.
    operating_point : Pose
        The scalar pose about which the outputs were linearised.
    C : ndarray, shape ``(2n + 1, 2)``
        Linearisation coefficients (Eq. 3.3), columns y (V·rad/m) and θ (V).
    v0 : ndarray, shape ``(2n + 1,)``
        WFI outputs at the operating point.
    image0 : ndarray, shape ``(m,)``
        (Rectified) image at the operating point, V.
    jacobian : ndarray, shape ``(m, 2)``
        ``∂r(Φ)/∂q`` at the operating point.
    rectify : bool
        Whether absolute-valued images were used (§3.6.2).
    """

    basis: FourierBasis
    operating_point: Pose
    C: np.ndarray
    v0: np.ndarray
    image0: np.ndarray
    jacobian: np.ndarray
    rectify: bool

    @property
    def C_pinv(self) -> np.ndarray:
        """Pseudo-inverse ``C† = (CᵀC)⁻¹Cᵀ`` (Eq. 3.4), shape ``(2, 2n + 1)``."""
        return np.linalg.pinv(self.C)

    @property
    def extraction(self) -> np.ndarray:
        """Designed state-extraction functions ``Σ_i C†_ji F_i(γ_k)`` (Eq. 3.5), ``(2, m)``."""
        return self.C_pinv @ self.basis.functions

    def estimator(self, kind: str = "designed",
                  orders: tuple[int, int] | None = None) -> Estimator:
        """An estimator with the chosen extraction functions (see the module notes).

        ``orders`` overrides the harmonic orders ``(n_y, n_θ)`` of the sinusoidal and mixed
        extractions (default ``(1, 2)``, and ``(1, 4)`` for mixed as in §3.6.2). With
        absolute-valued images in a mixed tunnel, ``sin 4γ``'s heading estimate changes sign
        across the tunnel while ``sin 2γ``'s does not (``docs/environments.md``).

        Parameters
        ----------
        kind : {"designed", "sinusoidal", "mixed"}, default "designed"
            The extraction functions (:data:`EXTRACTIONS`).
        orders : (int, int), optional
            Harmonic orders ``(n_y, n_θ)`` of ``sin n γ`` for the sinusoidal and mixed
            extractions; default ``(1, 4)`` for a design on absolute-valued images
            (``rectify=True``), else ``(1, 2)``. Not allowed with ``"designed"``.

        Returns
        -------
        Estimator
            ``q̂ = W (Φ − Φ₀)`` with the chosen functions.

        Raises
        ------
        ParameterError
            For an unknown ``kind`` or invalid ``orders``.
        DesignError
            For ``"mixed"`` without ``rectify``, or functions that do not observe both states.
        """
        check_choice("extraction", kind, EXTRACTIONS)
        if orders is not None and kind == "designed":
            raise ParameterError("orders", orders, "only for the sinusoidal and mixed extractions")
        if kind == "designed":
            weights = self.extraction * self.basis.delta_gamma
        else:
            if kind == "mixed" and not self.rectify:
                raise DesignError(
                    "the 'mixed' extraction works on absolute-valued images: design with "
                    "rectify=True (§3.6.2)"
                )
            if orders is None:
                orders = (1, 4) if self.rectify else (1, 2)
            elif len(orders) != 2 or any(int(n) != n or n < 1 for n in orders):
                raise ParameterError("orders", orders, "must be two positive integers")
            orders = tuple(int(n) for n in orders)
            gamma = self.basis.gamma
            raw = np.array([np.sin(order * gamma) for order in orders]) * self.basis.delta_gamma
            gain = raw @ self.jacobian
            if abs(np.linalg.det(gain)) <= 1e-12 * np.linalg.norm(gain) ** 2:
                raise DesignError(
                    f"sin {orders[0]}γ / sin {orders[1]}γ do not observe both states at this "
                    "operating point"
                )
            weights = np.linalg.solve(gain, raw)
        return Estimator(weights=weights, reference=self.image0, rectify=self.rectify, kind=kind)


def design(
    model: FieldModel,
    sensor: RingSensor,
    operating_point: Pose | object = (0.0, 0.0, 0.0),
    *,
    harmonics: int = 4,
    lateral_step: float = 1e-3,
    heading_step: float = 1e-2,
    rectify: bool = False,
) -> Design:
    """Design the WFI estimator (Algorithm 1) of ``model`` at ``operating_point``.

    Parameters
    ----------
    model : FieldModel
        Any forward model with ``image(sensor, poses)``.
    sensor : RingSensor
        The sensor.
    operating_point : Pose or array_like ``(x, y, θ)``
        The desired steady state (scalar pose).
    harmonics : int, default 4
        Highest Fourier order ``n``.
    lateral_step, heading_step : float
        Steps ``h`` of the five-point central difference, in m and rad.
    rectify : bool, default False
        Design on absolute-valued images (§3.6.2).

    Raises
    ------
    DesignError
        If ``C`` is rank deficient; the message says which states are unobservable.
    GeometryError
        If the operating point (or the difference stencil around it) leaves the environment.
    """
    point = as_pose(operating_point, parameter="operating_point")
    if point.shape != ():
        raise ParameterError("operating_point", point.as_array().tolist(), "must be one pose")
    steps = np.array(
        [check_positive("lateral_step", lateral_step), check_positive("heading_step", heading_step)]
    )
    basis = FourierBasis(sensor.receptors, harmonics)
    offsets = np.zeros((1 + 2 * len(_STENCIL), 2))
    for state in range(2):
        offsets[1 + state * len(_STENCIL) : 1 + (state + 1) * len(_STENCIL), state] = (
            _STENCIL * steps[state]
        )
    images = model.image(sensor, relative_poses(point, offsets))
    if rectify:
        images = np.abs(images)
    image0 = images[0]
    jacobian = np.empty((sensor.receptors, 2))
    for state in range(2):
        block = images[1 + state * len(_STENCIL) : 1 + (state + 1) * len(_STENCIL)]
        jacobian[:, state] = _WEIGHTS @ block / steps[state]
    C = basis.outputs(jacobian.T).T
    _check_rank(C)
    return Design(
        basis=basis,
        operating_point=point,
        C=C,
        v0=basis.outputs(image0),
        image0=image0,
        jacobian=jacobian,
        rectify=rectify,
    )


def _check_rank(C: np.ndarray) -> None:
    norms = np.linalg.norm(C, axis=0)
    scale = norms.max()
    if scale == 0.0 or not np.isfinite(scale):
        raise DesignError("C is zero: the images do not change with either state here")
    dead = [STATE_NAMES[j] for j in range(2) if norms[j] <= 1e-9 * scale]
    if dead:
        raise DesignError(
            f"C is rank deficient: state(s) {', '.join(dead)} unobservable at this operating "
            f"point (column norms {norms[0]:.3g}, {norms[1]:.3g})"
        )
    # columns scaled to unit norm, so the test is about direction, not units
    singular = np.linalg.svd(C / norms, compute_uv=False)
    if singular[-1] <= 1e-9 * singular[0]:
        raise DesignError(
            "C is rank deficient: y and theta change the images in the same way here; only "
            "their combination is observable"
        )
