"""The validation table of docs/solver.md: every case meets its stated tolerance.

The cases, their tolerances and the reasons for them are defined once, in
:mod:`electrolocation.field.bem.validation` (the docs table is generated from the same code by
``benchmarks/validation_table.py``). References are independent of the solver: the analytic
method-of-images models, exact 2D solutions, the finite-element reference, and invariants.
"""

import pytest

from electrolocation.field.bem.validation import CASES, run_case


@pytest.mark.parametrize("name", sorted(CASES))
def test_validation_case(name):
    if name == "fem":
        pytest.importorskip("skfem")
        pytest.importorskip("triangle")
    rows = run_case(name)
    assert rows
    for row in rows:
        detail = (f"{row.name}: error {row.error:.3e} (tolerance {row.tolerance:.1e}), "
                  f"rate {row.rate} (minimum {row.min_rate}); {row.justification}")
        assert row.error <= row.tolerance, detail
        if row.min_rate is not None:
            assert row.rate >= row.min_rate, detail
