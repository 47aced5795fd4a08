"""Vehicle parameter validation (engine.vehicle): what a Monte-Carlo run's copy is checked for."""

from __future__ import annotations

import pytest

from engine.errors import InvalidParameterError
from engine.presets import M690A


def test_inertia_with_products_is_checked_positive_definite() -> None:
    # Diagonal: the eigenvalues are the diagonal (no numpy.linalg needed), each bounded > 0.
    assert M690A.with_changes(ixx_kg_m2=0.05).ixx_kg_m2 == 0.05
    # Products of inertia that keep the tensor positive definite are accepted ...
    assert M690A.with_changes(ixz_kg_m2=0.01).ixz_kg_m2 == 0.01
    # ... and ones that do not are refused, naming the field, as before (eigenvalues of
    # [[0.09, 0, -0.2], [0, 0.09, 0], [-0.2, 0, 0.16]] include -0.08).
    with pytest.raises(InvalidParameterError, match="positive definite") as err:
        M690A.with_changes(ixz_kg_m2=0.2)
    assert err.value.field == "ixx_kg_m2"


def test_every_numeric_field_is_checked_finite() -> None:
    for name in ("mass_kg", "battery_filter_time_constant_s", "ixy_kg_m2"):
        with pytest.raises(InvalidParameterError, match="finite") as err:
            M690A.with_changes(**{name: float("nan")})
        assert err.value.field == name
