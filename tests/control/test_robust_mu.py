"""μ bounds on matrices whose structured singular value is known in closed form."""

import numpy as np
import pytest

from electrolocation.errors import ParameterError
from electrolocation.jobs.robust.mu import mu_lower_bound, mu_upper_bound


def _complex(rng, *shape):
    return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)


@pytest.mark.parametrize("n", [2, 4, 9])
def test_rank_one_scalar_blocks_is_sum_of_products(rng, n):
    # μ(u vᵀ) = Σ |u_i v_i| for independent complex scalars; badly scaled on purpose (u large
    # where v is small), so that σ_max(u vᵀ) = |u||v| is far above μ
    scale = 10.0 ** np.linspace(-2.0, 2.0, n)
    u = _complex(rng, n) * scale
    v = _complex(rng, n) / scale
    exact = np.sum(np.abs(u * v))
    bound = mu_upper_bound(np.outer(u, v))
    np.testing.assert_allclose(bound.value, exact, rtol=1e-9)
    assert bound.unscaled > 10.0 * exact  # the scaling did real work
    np.testing.assert_allclose(mu_lower_bound(np.outer(u, v)), exact, rtol=1e-9)


def test_rank_one_with_zero_entries(rng):
    # a zero u_i (as M(0) has for the θ elements): the optimal D lies at the box edge
    u = np.array([2.0, 0.0, 0.5, 0.0]) + 0j
    v = _complex(rng, 4)
    exact = np.sum(np.abs(u * v))
    np.testing.assert_allclose(mu_upper_bound(np.outer(u, v)).value, exact, rtol=1e-8)


def test_diagonal_is_largest_entry(rng):
    diag = _complex(rng, 5)
    assert mu_upper_bound(np.diag(diag)).value == pytest.approx(np.max(np.abs(diag)), rel=1e-12)


def test_one_full_block_is_largest_singular_value(rng):
    m = _complex(rng, 4, 4)
    bound = mu_upper_bound(m, blocks=[4])
    assert bound.value == pytest.approx(np.linalg.norm(m, 2), rel=1e-12)
    # two 2×2 full blocks lie between the scalar-block value and σ_max
    scalar = mu_upper_bound(m).value
    two = mu_upper_bound(m, blocks=[2, 2]).value
    assert scalar <= two + 1e-9 <= np.linalg.norm(m, 2) + 2e-9


@pytest.mark.parametrize("n", [2, 3])
def test_upper_bound_is_exact_for_up_to_three_blocks(rng, n):
    # Doyle (1982): the D-scaling bound equals μ for ≤ 3 blocks; μ = max_Q ρ(QM)
    for _ in range(4):
        m = _complex(rng, n, n)
        upper = mu_upper_bound(m).value
        lower = mu_lower_bound(m)
        assert upper < np.linalg.norm(m, 2)  # strictly better than D = I on these draws
        np.testing.assert_allclose(upper, lower, rtol=1e-7)


def test_bounds_bracket_mu_for_four_blocks(rng):
    for _ in range(3):
        m = _complex(rng, 4, 4)
        upper = mu_upper_bound(m).value
        lower = mu_lower_bound(m)
        assert lower <= upper * (1 + 1e-9)
        # spectral radius ≤ μ ≤ σ_max
        assert np.max(np.abs(np.linalg.eigvals(m))) <= upper * (1 + 1e-9)
        assert upper <= np.linalg.norm(m, 2) * (1 + 1e-12)


def test_scaling_invariance_and_warm_start(rng):
    m = _complex(rng, 3, 3)
    value = mu_upper_bound(m).value
    assert mu_upper_bound(7.5 * m).value == pytest.approx(7.5 * value, rel=1e-8)
    d = np.array([1.0, 3.0, 0.2])
    assert mu_upper_bound(np.diag(d) @ m @ np.diag(1 / d)).value == pytest.approx(value, rel=1e-7)
    start = mu_upper_bound(m).scaling
    assert mu_upper_bound(m, initial_scaling=start).value == pytest.approx(value, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"matrix": np.ones((2, 3))}, "square"),
        ({"matrix": np.array([[1.0, np.nan], [0.0, 1.0]])}, "finite"),
        ({"matrix": np.eye(3), "blocks": [1, 1]}, "add up to 3"),
        ({"matrix": np.eye(2), "blocks": [0, 2]}, "at least 1"),
        ({"matrix": np.eye(2), "initial_scaling": [1.0, -1.0]}, "positive"),
    ],
)
def test_bad_input(kwargs, needle):
    with pytest.raises(ParameterError, match=needle):
        mu_upper_bound(**kwargs)
