"""Exact 2D solutions of the transmission problem, the references the solver is validated on.

All return the perturbation potential (V) at ``points`` outside the inclusion for line (``k = 0``)
or modal (``k > 0``) sources of strength ``currents`` in water of admittivity ``γ``, with the
kernels of :mod:`.system`: ``G_k = K₀(k r)/2π``, ``G_0 = −ln r/2π``, divided by ``γ``.

* :func:`disc_image` — a disc of contrast κ, ``k = 0`` (``docs/physics.md``): the image of a
  line source ``q`` at ``s`` is ``−β q`` at the inverse point ``c + (s − c) a²/|s − c|²`` plus
  ``+β q`` at the centre, ``β = (κ − 1)/(κ + 1)`` (``β = 1`` for a floating perfect conductor);
* :func:`disc_modal` — a disc for ``−Δ + k²`` by separation of variables: with Graf's theorem the
  incident field is ``Σ_n ε_n K_n(kρ_s) I_n(kr) cos n(φ − ψ)`` near the disc and the scattered
  mode ``n`` has amplitude
  ``A_n = (κ − 1) I_n'(ka) I_n(ka) K_n(kρ_s) / (K_n'(ka) I_n(ka) − κ I_n'(ka) K_n(ka))``
  (``−I_n(ka) K_n(kρ_s)/K_n(ka)`` for a perfect conductor, at potential 0);
* :func:`ellipse_image` — an ellipse, ``k = 0``, by separation in elliptic coordinates
  ``z = c cosh(μ + iν)``: with ``ln|z − z'| = μ' + ln(c/2) − Σ (2/n) e^{−nμ'}
  (cosh nμ cos nν cos nν' + sinh nμ sin nν sin nν')`` for ``μ < μ'``, continuity and flux
  at ``μ = μ₀`` give the scattered modes ``e^{−nμ}`` with coefficients
  ``α_n = (1 − κ) sinh(nμ₀) e^{nμ₀} / (1 + κ tanh nμ₀)`` (cosine) and
  ``β_n = (1 − κ) cosh(nμ₀) e^{nμ₀} / (1 + κ coth nμ₀)`` (sine).

Contrasts may be complex; ``contrast=numpy.inf`` is a perfect conductor.
"""

from __future__ import annotations

import numpy as np
import scipy.special as sp

__all__ = ["disc_image", "disc_modal", "ellipse_image"]


def _beta(contrast: complex) -> complex:
    return 1.0 if np.isinf(contrast) else (contrast - 1.0) / (contrast + 1.0)


def disc_image(sources: np.ndarray, currents: np.ndarray, points: np.ndarray,
               center: tuple[float, float], radius: float, contrast: complex,
               water_admittivity: complex = 1.0) -> np.ndarray:
    """Perturbation at points ``(M, 2)`` of line sources ``(J, 2)`` near a disc (``k = 0``).

    Parameters
    ----------
    sources : array_like, shape ``(J, 2)``
        Source positions, m (outside the inclusion).
    currents : array_like, shape ``(J,)``
        Source strengths, A/m for line sources.
    points : array_like, shape ``(M, 2)``
        Evaluation points outside the inclusion, m.
    center : (float, float)
        Centre of the inclusion, m.
    radius : float
        Disc radius, m.
    contrast : complex
        Contrast κ = γ_disc / γ_water (``numpy.inf``: a floating perfect conductor).
    water_admittivity : complex, default 1.0
        Admittivity γ of the water, S/m.

    Returns
    -------
    ndarray of complex, shape ``(M,)``
        The perturbation potential, V (for currents in A/m).
    """
    c = np.asarray(center, dtype=float)
    s = np.asarray(sources, dtype=float) - c
    x = np.asarray(points, dtype=float) - c
    inverse = s * (radius**2 / np.sum(s * s, axis=-1))[:, None]
    beta = _beta(contrast)

    def log_distance(a, b):
        return 0.5 * np.log(np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1))

    # potential −ln r/2π of charges −βq at the inverse points and +βq at the centre
    value = -(-beta * log_distance(x, inverse) + beta * log_distance(x, 0 * inverse))
    return (value @ np.asarray(currents)) / (2 * np.pi * water_admittivity)


def disc_modal(sources: np.ndarray, currents: np.ndarray, points: np.ndarray,
               center: tuple[float, float], radius: float, contrast: complex,
               wavenumber: float, water_admittivity: complex = 1.0,
               order: int = 80) -> np.ndarray:
    """Modal perturbation at points ``(M, 2)`` of sources ``(J, 2)`` near a disc (``k > 0``).

    Parameters
    ----------
    sources : array_like, shape ``(J, 2)``
        Source positions, m (outside the inclusion).
    currents : array_like, shape ``(J,)``
        Source strengths, A for point sources.
    points : array_like, shape ``(M, 2)``
        Evaluation points outside the inclusion, m.
    center : (float, float)
        Centre of the inclusion, m.
    radius : float
        Disc radius, m.
    contrast : complex
        Contrast κ = γ_disc / γ_water (``numpy.inf``: a perfect conductor at potential 0).
    wavenumber : float
        The wavenumber k, 1/m (> 0).
    water_admittivity : complex, default 1.0
        Admittivity γ of the water, S/m.
    order : int, default 80
        Highest angular mode ``n`` of the series.

    Returns
    -------
    ndarray of complex, shape ``(M,)``
        The modal perturbation ``ũ(x; k)``, V·m for currents in A.
    """
    c = np.asarray(center, dtype=float)
    s = np.asarray(sources, dtype=float) - c
    x = np.asarray(points, dtype=float) - c
    k, a = float(wavenumber), float(radius)
    rho, psi = np.hypot(s[:, 0], s[:, 1]), np.arctan2(s[:, 1], s[:, 0])
    r, phi = np.hypot(x[:, 0], x[:, 1]), np.arctan2(x[:, 1], x[:, 0])
    n = np.arange(order + 1)[:, None]
    i_a, k_a = sp.iv(n, k * a), sp.kv(n, k * a)
    if np.isinf(contrast):
        ratio = -i_a / k_a
    else:
        ip_a, kp_a = sp.ivp(n, k * a), sp.kvp(n, k * a)
        ratio = (contrast - 1.0) * ip_a * i_a / (kp_a * i_a - contrast * ip_a * k_a)
    eps = np.where(n == 0, 1.0, 2.0)
    total = np.zeros(len(x), dtype=complex)
    for j in range(len(s)):
        # K_n(kρ) K_n(kr) / K_n(ka)² stays finite: use the scaled functions
        coeff = eps * ratio * sp.kv(n, k * rho[j])  # (order+1, 1)
        modes = coeff * sp.kv(n, k * r[None, :]) * np.cos(n * (phi[None, :] - psi[j]))
        total += currents[j] * np.sum(np.nan_to_num(modes, nan=0.0, posinf=0.0, neginf=0.0), axis=0)
    return total / (2 * np.pi * water_admittivity)


def ellipse_image(sources: np.ndarray, currents: np.ndarray, points: np.ndarray,
                  center: tuple[float, float], semi_axes: tuple[float, float], angle: float,
                  contrast: complex, water_admittivity: complex = 1.0,
                  order: int = 200) -> np.ndarray:
    """Perturbation at points ``(M, 2)`` of line sources ``(J, 2)`` near an ellipse (``k = 0``).

    ``semi_axes = (a, b)`` with ``a > b``, the first turned by ``angle`` from +x.

    Parameters
    ----------
    sources : array_like, shape ``(J, 2)``
        Source positions, m (outside the inclusion).
    currents : array_like, shape ``(J,)``
        Source strengths, A/m for line sources.
    points : array_like, shape ``(M, 2)``
        Evaluation points outside the inclusion, m.
    center : (float, float)
        Centre of the inclusion, m.
    semi_axes : (float, float)
        Semi-axes ``(a, b)``, m, with ``a > b``.
    angle : float
        Angle of the ``a`` axis from +x, rad.
    contrast : complex
        Contrast κ = γ_ellipse / γ_water (``numpy.inf``: a floating perfect conductor).
    water_admittivity : complex, default 1.0
        Admittivity γ of the water, S/m.
    order : int, default 200
        Highest elliptic mode ``n`` of the series.

    Returns
    -------
    ndarray of complex, shape ``(M,)``
        The perturbation potential, V (for currents in A/m).

    Raises
    ------
    ValueError
        Unless ``a > b``.
    """
    a, b = semi_axes
    if not a > b:
        raise ValueError("ellipse_image needs a > b (turn the ellipse with angle)")
    focal = np.sqrt(a * a - b * b)
    mu0 = np.arctanh(b / a)
    rot = np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])

    def elliptic(xy):
        local = (np.asarray(xy, dtype=float) - np.asarray(center)) @ rot.T
        w = np.arccosh((local[:, 0] + 1j * local[:, 1]) / focal + 0j)
        w = np.where(w.real < 0, -w, w)  # principal branch with μ ≥ 0
        return w.real, w.imag

    mu_s, nu_s = elliptic(sources)
    mu, nu = elliptic(points)
    n = np.arange(1, order + 1)[:, None]
    kappa = np.inf if np.isinf(contrast) else complex(contrast)
    if np.isinf(kappa):
        alpha = -np.cosh(n * mu0) * np.exp(n * mu0)
        beta = -np.sinh(n * mu0) * np.exp(n * mu0)
    else:
        alpha = (1 - kappa) * np.sinh(n * mu0) * np.exp(n * mu0) / (1 + kappa * np.tanh(n * mu0))
        beta = (1 - kappa) * np.cosh(n * mu0) * np.exp(n * mu0) / (1 + kappa / np.tanh(n * mu0))
    total = np.zeros(len(mu), dtype=complex)
    for j in range(len(mu_s)):
        # u₀ = … + Σ e_n (cosh nμ C_n + sinh nμ S_n), e_n = q e^{−nμ'}/(π γ n) (−ln r/2π kernel)
        weight = np.exp(-n * (mu_s[j] + mu[None, :])) / (np.pi * n)
        modes = weight * (alpha * np.cos(n * nu[None, :]) * np.cos(n * nu_s[j])
                          + beta * np.sin(n * nu[None, :]) * np.sin(n * nu_s[j]))
        total += currents[j] * np.sum(modes, axis=0)
    return total / water_admittivity
