r"""Contact force law between a rigid impactor sphere and the discrete elements.

Normal (overlap delta = R + r_j - |x_j - X| > 0):

- ``linear``: F_n = k_n delta with k_n = E_DE pi r_j^2 / r_j, the link law's stiffness of a sphere against a
  wall (YADE CPM uses the same for sphere-wall contacts: A = pi r^2, d0 = r; physics-notes §2.1);
- ``hertz``: F_n = 4/3 E* sqrt(R*) delta^(3/2), 1/E* = (1 - nu_i^2)/E_i + (1 - nu_c^2)/E_c with the impactor's
  and the concrete's macroscopic moduli, R* = R r_j / (R + r_j) (Johnson, Contact Mechanics, 1985, §4.2).

Tangential: an incremental spring k_t = shear_ratio * (dF_n/d delta) on the relative velocity of the contact
point, capped by Coulomb friction mu F_n (radial return); it is reset when the contact opens.

Closed forms used by the tests: contact duration of a head-on impact, linear pi sqrt(m*/k_n), Hertz
2.868 (m*^2 / (R* E*^2 v))^(1/5) (Johnson eq. 11.24), restitution 1 (no damping).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from femdem.errors import InputError


class NormalLaw(enum.Enum):
    LINEAR = "linear"
    HERTZ = "hertz"


@dataclass(frozen=True)
class ImpactorContact:
    """Parameters of the impactor-sphere contact (SI units)."""

    law: NormalLaw = NormalLaw.LINEAR
    young_de: float = 3e10          # E_DE of the DE spheres [Pa] (linear law)
    impactor_young: float = 2.1e11  # E_i [Pa] (hertz)
    impactor_poisson: float = 0.3
    concrete_young: float = 3.4e10  # E_c [Pa] (hertz)
    concrete_poisson: float = 0.2
    friction: float = 0.5           # mu [-]
    shear_ratio: float = 0.2        # k_t / k_n [-]

    def __post_init__(self):
        if not isinstance(self.law, NormalLaw):
            try:
                object.__setattr__(self, "law", NormalLaw(self.law))
            except ValueError:
                raise InputError(f"impactor.law = {self.law!r}: must be 'linear' or 'hertz'") from None
        for name in ("young_de", "impactor_young", "concrete_young"):
            if not getattr(self, name) > 0:
                raise InputError(f"impactor.{name} = {getattr(self, name):g}: must be > 0")
        for name in ("impactor_poisson", "concrete_poisson"):
            if not 0 <= getattr(self, name) < 0.5:
                raise InputError(f"impactor.{name} = {getattr(self, name):g}: must be in [0, 0.5)")
        if not self.friction >= 0:
            raise InputError(f"impactor.friction = {self.friction:g}: must be >= 0")
        if not 0 <= self.shear_ratio <= 1:
            raise InputError(f"impactor.shear_ratio = {self.shear_ratio:g}: must be in [0, 1]")

    @property
    def effective_modulus(self) -> float:
        """E* of the Hertz law [Pa]."""
        return 1.0 / ((1 - self.impactor_poisson**2) / self.impactor_young
                      + (1 - self.concrete_poisson**2) / self.concrete_young)

    @property
    def law_code(self) -> int:
        return 0 if self.law is NormalLaw.LINEAR else 1


def linear_stiffness(young_de: float, r: float) -> float:
    """k_n of the linear law for a DE sphere of radius r [N/m]."""
    return young_de * math.pi * r


def hertz_duration(m_eff: float, r_eff: float, e_star: float, v: float) -> float:
    """Duration of a head-on elastic Hertz impact at approach speed v [s] (Johnson eq. 11.24)."""
    return 2.868 * (m_eff**2 / (r_eff * e_star**2 * v)) ** 0.2
