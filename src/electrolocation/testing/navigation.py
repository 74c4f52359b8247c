"""The navigation contracts: estimators and controllers, batched over trajectories."""

from __future__ import annotations

import copy

import numpy as np

from ..navigate.protocols import Controller, Estimator

__all__ = ["check_controller", "check_estimator"]


def _sequence(rng: np.random.Generator, steps: int, rows: int, width: int,
              scale: float) -> np.ndarray:
    return scale * rng.standard_normal((steps, rows, width))


def check_estimator(estimator: Estimator, *, images: np.ndarray | None = None,
                    receptors: int | None = None, dt: float = 0.05, seed: int = 0) -> None:
    """Assert the :class:`~electrolocation.navigate.Estimator` contract.

    Checked: ``reset`` and ``estimate`` exist; estimates have shape ``(K, 2)`` and are finite;
    trajectories are independent — three stepped together give what each gives stepped
    alone, and stepping a subset (``index``) leaves the others' state alone; ``reset``
    forgets everything (the same sequence after a reset gives the same estimates); an optional
    ``uncertainty`` has shape ``(N, 2)`` and holds non-negative standard deviations or NaN.

    Parameters
    ----------
    estimator : Estimator
        The implementation under test (copied, so its state is left as it was).
    images : ndarray, shape ``(T, 3, m)``, optional
        A sequence of images for three trajectories, V (default: seeded small random images).
    receptors : int, optional
        ``m`` for the default images (default: ``estimator.receptors``, else 16).
    dt : float
        Control period, s.
    seed : int
        Seed of the default images and commands.

    Raises
    ------
    AssertionError
        Naming the clause that failed.
    """
    if not isinstance(estimator, Estimator):
        raise AssertionError("check_estimator: no reset(count) and estimate(images, …)")
    rng = np.random.default_rng(seed)
    m = receptors or getattr(estimator, "receptors", 16)
    if images is None:
        images = _sequence(rng, 4, 3, m, 1e-4)
    images = np.asarray(images, dtype=float)
    steps = images.shape[0]
    commands = 0.1 * rng.standard_normal((steps, 3))

    def run(est: Estimator, rows: np.ndarray) -> np.ndarray:
        est.reset(3)
        out = []
        for k in range(steps):
            previous = commands[k - 1, rows] if k else np.zeros(rows.size)
            out.append(est.estimate(images[k, rows], dt=dt, index=rows,
                                    previous_commands=previous))
        return np.asarray(out)

    stepped = copy.deepcopy(estimator)
    together = run(stepped, np.arange(3))
    if together.shape != (steps, 3, 2) or not np.all(np.isfinite(together)):
        raise AssertionError(f"estimate() must return finite (K, 2) arrays, got "
                             f"{together.shape[1:]}")
    uncertainty = getattr(stepped, "uncertainty", None)
    if uncertainty is not None:
        sigma = np.asarray(uncertainty, dtype=float)
        if sigma.shape != (3, 2) or np.any(sigma[np.isfinite(sigma)] < 0) \
                or np.any(np.isinf(sigma)):
            raise AssertionError("uncertainty must be (N, 2) standard deviations (≥ 0, or NaN "
                                 f"for none), got shape {sigma.shape}")
    for row in range(3):
        alone = run(copy.deepcopy(estimator), np.array([row]))
        np.testing.assert_allclose(alone[:, 0], together[:, row], rtol=1e-9, atol=1e-12,
                                   err_msg="trajectories stepped together must equal each "
                                   "stepped alone")
    again = copy.deepcopy(estimator)
    run(again, np.arange(3))
    np.testing.assert_allclose(run(again, np.arange(3)), together, rtol=1e-12, atol=1e-15,
                               err_msg="reset() must forget all state")


def check_controller(controller: Controller, *, estimates: np.ndarray | None = None,
                     dt: float = 0.05, seed: int = 0) -> None:
    """Assert the :class:`~electrolocation.navigate.Controller` contract.

    Checked: ``reset`` and ``command`` exist; commands have shape ``(K,)`` and are finite;
    trajectories are independent (together equals alone; a subset leaves the others' state
    alone); ``reset`` forgets everything.

    Parameters
    ----------
    controller : Controller
        The implementation under test (copied, so its state is left as it was).
    estimates : ndarray, shape ``(T, 3, 2)``, optional
        A sequence of estimates for three trajectories (default: seeded random, centimetres
        and tenths of a radian).
    dt : float
        Control period, s.
    seed : int
        Seed of the default estimates.

    Raises
    ------
    AssertionError
        Naming the clause that failed.
    """
    if not isinstance(controller, Controller):
        raise AssertionError("check_controller: no reset(count) and command(estimates, …)")
    rng = np.random.default_rng(seed)
    if estimates is None:
        estimates = rng.standard_normal((6, 3, 2)) * np.array([0.02, 0.2])
    estimates = np.asarray(estimates, dtype=float)

    def run(ctrl: Controller, rows: np.ndarray) -> np.ndarray:
        ctrl.reset(3)
        return np.asarray([ctrl.command(e[rows], dt=dt, index=rows) for e in estimates])

    together = run(copy.deepcopy(controller), np.arange(3))
    if together.shape != (estimates.shape[0], 3) or not np.all(np.isfinite(together)):
        raise AssertionError(f"command() must return finite (K,) arrays, got "
                             f"{together.shape[1:]}")
    for row in range(3):
        alone = run(copy.deepcopy(controller), np.array([row]))
        np.testing.assert_allclose(alone[:, 0], together[:, row], rtol=1e-9, atol=1e-12,
                                   err_msg="trajectories stepped together must equal each "
                                   "stepped alone")
    again = copy.deepcopy(controller)
    run(again, np.arange(3))
    np.testing.assert_allclose(run(again, np.arange(3)), together, rtol=1e-12, atol=1e-15,
                               err_msg="reset() must forget all state")
