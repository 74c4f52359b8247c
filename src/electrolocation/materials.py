"""Materials as data: conductivity and relative permittivity, complex admittivity.

The complex admittivity at angular frequency ω is ``γ = σ + iωε₀ε_r`` (S/m). Two sets are
provided:

* :data:`PRESETS` — physical values at low frequency (tap water, metals, wood, PVC), the default;
* :data:`TABLE_4_2` — the dissertation's Table 4.2, given there as (ε_r, tan δ) at 100 Hz and
  converted with ``σ = ω ε₀ ε_r tan δ``. Taken literally its water is an almost loss-free
  dielectric (see ``docs/physics.md``).

Results should say which set they used.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ._validation import check_choice, check_nonnegative, check_positive

__all__ = [
    "PERFECT_CONDUCTOR_CONTRAST",
    "PRESETS",
    "TABLE_4_2",
    "VACUUM_PERMITTIVITY",
    "Material",
    "get_material",
]

#: Vacuum permittivity ε₀ in F/m.
VACUUM_PERMITTIVITY = 8.8541878128e-12

#: Default |κ| = |γ_obstacle / γ_water| from which the numerical models treat an obstacle as a
#: perfect conductor (aluminium and steel in tap water are at 1e8–1e9).
PERFECT_CONDUCTOR_CONTRAST = 1e6


@dataclass(frozen=True)
class Material:
    """An isotropic linear material.

    Parameters
    ----------
    name : str
        Label used in reports and plots.
    conductivity : float
        Electrical conductivity σ in S/m (≥ 0).
    relative_permittivity : float
        Relative permittivity ε_r (> 0).
    """

    name: str
    conductivity: float
    relative_permittivity: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "conductivity", check_nonnegative("conductivity", self.conductivity)
        )
        object.__setattr__(
            self,
            "relative_permittivity",
            check_positive("relative_permittivity", self.relative_permittivity),
        )

    @classmethod
    def from_loss_tangent(
        cls, name: str, relative_permittivity: float, loss_tangent: float, frequency: float
    ) -> Material:
        """Build a material from (ε_r, tan δ) quoted at ``frequency`` (Hz), as in Table 4.2.

        The conductivity is ``σ = ω ε₀ ε_r tan δ`` at that frequency.

        Parameters
        ----------
        name : str
            The material's name.
        relative_permittivity : float
            ``ε_r``.
        loss_tangent : float
            ``tan δ`` (≥ 0).
        frequency : float
            Frequency at which ``tan δ`` is quoted, Hz (> 0).

        Returns
        -------
        Material
            The material, conductivity in S/m.
        """
        frequency = check_positive("frequency", frequency)
        loss_tangent = check_nonnegative("loss_tangent", loss_tangent)
        omega = 2.0 * np.pi * frequency
        sigma = omega * VACUUM_PERMITTIVITY * relative_permittivity * loss_tangent
        return cls(name, sigma, relative_permittivity)

    def admittivity(self, frequency: float) -> complex:
        """Complex admittivity ``σ + iωε₀ε_r`` in S/m at ``frequency`` in Hz (0 for DC).

        Parameters
        ----------
        frequency : float
            Frequency, Hz (≥ 0).

        Returns
        -------
        complex
            Admittivity, S/m.
        """
        frequency = check_nonnegative("frequency", frequency)
        omega = 2.0 * np.pi * frequency
        return complex(self.conductivity, omega * VACUUM_PERMITTIVITY * self.relative_permittivity)

    def contrast(self, medium: Material, frequency: float) -> complex:
        """Admittivity contrast ``κ = γ_self / γ_medium`` at ``frequency`` (Hz).

        Parameters
        ----------
        medium : Material
            The surrounding medium (usually water).
        frequency : float
            Frequency, Hz (≥ 0).

        Returns
        -------
        complex
            The contrast κ (dimensionless).
        """
        return self.admittivity(frequency) / medium.admittivity(frequency)


#: Physical low-frequency values (the default set).
PRESETS = MappingProxyType(
    {
        # Tap water spans roughly 0.005-0.05 S/m; 0.01 S/m is a typical mid value.
        "water": Material("water", 0.01, 80.0),
        "aluminium": Material("aluminium", 3.5e7, 1.0),
        "steel": Material("steel", 1.45e6, 1.0),  # stainless steel
        "wood": Material("wood", 1e-4, 5.0),  # wet wood; dry wood is orders of magnitude lower
        "pvc": Material("pvc", 1e-14, 3.4),
        "glass": Material("glass", 1e-12, 6.0),
    }
)

#: The dissertation's Table 4.2 (ε_r, tan δ at 100 Hz) converted to (σ, ε_r).
TABLE_4_2 = MappingProxyType(
    {
        "water": Material.from_loss_tangent("water", 80.0, 5.542e-8, 100.0),
        "aluminium": Material.from_loss_tangent("aluminium", 1.3e14, 3e12, 100.0),
        "wood": Material.from_loss_tangent("wood", 5.0, 0.04, 100.0),
    }
)

_SETS = MappingProxyType({"presets": PRESETS, "table-4.2": TABLE_4_2})


def get_material(name: str, *, material_set: str = "presets") -> Material:
    """Look a material up by name.

    Parameters
    ----------
    name : str
        Material name, e.g. ``"water"`` or ``"aluminium"``.
    material_set : {"presets", "table-4.2"}
        Which data set to use.

    Raises
    ------
    UnknownNameError
        For an unknown name, suggesting the closest valid one.
    """
    check_choice("material_set", material_set, _SETS)
    table = _SETS[material_set]
    check_choice("material", name, table)
    return table[name]
