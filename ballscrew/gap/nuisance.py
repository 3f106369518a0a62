"""Nuisance parameters: material data known only within stated tolerances.

The blind check jitters them within these tolerances; the diagnosis does not know their values
and carries their effect on the predictions as model covariance (linearised marginalisation,
Gelman et al., Bayesian Data Analysis, sec. 3.5), so that they cannot pose as an effect.
"""

from __future__ import annotations

import dataclasses

from ballscrew.errors import InputError

# name: (kind, tolerance) -- handbook scatter of steel data (e.g. VDEh / Incropera Table A.1)
NUISANCE = {
    "conductivity": ("relative", 0.03),  # thermal conductivity of every material, +-3 %
    "emissivity": ("absolute", 0.03),  # surface emissivity, +-0.03
    "youngs_modulus": ("relative", 0.01),  # Young's modulus, +-1 %
}


def apply_nuisance(spec, values: dict[str, float] | None):
    """A copy of ``spec`` with nuisance deviations ``values`` (in units of the tolerance kind).

    ``values["conductivity"] = 0.02`` scales every conductivity by 1.02; ``emissivity`` adds.
    """
    if not values:
        return spec
    unknown = set(values) - set(NUISANCE)
    if unknown:
        raise InputError(f"nuisance {sorted(unknown)} unknown; allowed {sorted(NUISANCE)}")
    mats = {}
    for name, m in spec.materials.items():
        k = m.thermal_conductivity_W_per_mK * (1.0 + values.get("conductivity", 0.0))
        eps = min(1.0, max(0.0, m.emissivity + values.get("emissivity", 0.0)))
        E = m.youngs_modulus_GPa * (1.0 + values.get("youngs_modulus", 0.0))
        mats[name] = dataclasses.replace(m, thermal_conductivity_W_per_mK=k, emissivity=eps, youngs_modulus_GPa=E)
    return spec.replace(materials=mats)
