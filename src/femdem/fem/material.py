"""Linear isotropic elasticity for the FE region (small strain), and the Voigt order used everywhere.

Stress and strain vectors are in **Voigt order** ``(xx, yy, zz, yz, xz, xy)`` (`VOIGT`); strains use
engineering shear (gamma_yz = 2 eps_yz). Hooke's law: ``sigma = lambda tr(eps) I + 2 mu eps``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from femdem.errors import InputError, require_positive

#: component names of a stress/strain vector; index k of a Voigt vector is the tensor entry VOIGT_PAIRS[k]
VOIGT = ("xx", "yy", "zz", "yz", "xz", "xy")
VOIGT_PAIRS = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


@dataclass(frozen=True)
class LinearElastic:
    """Isotropic linear elastic material.

    Parameters
    ----------
    young : float
        Young's modulus E [Pa], > 0.
    poisson : float
        Poisson's ratio nu [-], 0 <= nu < 0.5.
    density : float
        Mass density rho [kg/m^3], > 0.
    """

    young: float
    poisson: float
    density: float

    def __post_init__(self):
        object.__setattr__(self, "young", require_positive("young", self.young))
        object.__setattr__(self, "density", require_positive("density", self.density))
        nu = float(self.poisson)
        if not (0.0 <= nu < 0.5):
            raise InputError(f"poisson = {nu:g}: must be in [0, 0.5)")
        object.__setattr__(self, "poisson", nu)

    @property
    def lame_lambda(self) -> float:
        """lambda = E nu / ((1 + nu)(1 - 2 nu)) [Pa]."""
        return self.young * self.poisson / ((1.0 + self.poisson) * (1.0 - 2.0 * self.poisson))

    @property
    def shear_modulus(self) -> float:
        """mu = E / (2 (1 + nu)) [Pa]."""
        return self.young / (2.0 * (1.0 + self.poisson))

    @property
    def p_wave_modulus(self) -> float:
        """M = lambda + 2 mu [Pa] (constrained modulus)."""
        return self.lame_lambda + 2.0 * self.shear_modulus

    @property
    def dilatational_speed(self) -> float:
        """c_d = sqrt((lambda + 2 mu) / rho) [m/s]: P-wave speed of the unbounded solid (or laterally
        constrained bar)."""
        return math.sqrt(self.p_wave_modulus / self.density)

    @property
    def bar_speed(self) -> float:
        """c_0 = sqrt(E / rho) [m/s]: long-wavelength P-wave speed in a bar with free lateral faces."""
        return math.sqrt(self.young / self.density)
