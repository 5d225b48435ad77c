"""Macroscopic concrete data (the targets of the calibration), validated at construction. SI units."""

from __future__ import annotations

from dataclasses import dataclass

from femdem.errors import InputError


@dataclass(frozen=True)
class Concrete:
    """Macroscopic properties of a concrete.

    young : Young's modulus E [Pa]; poisson : Poisson's ratio nu [-], 0 <= nu < 0.5;
    tensile_strength : f_t [Pa]; compressive_strength : f_c [Pa] (positive); density : rho [kg/m^3].
    """

    young: float
    poisson: float
    tensile_strength: float
    compressive_strength: float
    density: float = 2400.0

    def __post_init__(self):
        for name, flag in (("young", "--young"), ("tensile_strength", "--tensile-strength"),
                           ("compressive_strength", "--compressive-strength"), ("density", "--density")):
            v = getattr(self, name)
            if not (v > 0 and v < float("inf")):
                raise InputError(f"{flag} = {v:g}: must be > 0")
        if not 0.0 <= self.poisson < 0.5:
            raise InputError(f"--poisson = {self.poisson:g}: must be in [0, 0.5)")
        if self.compressive_strength <= self.tensile_strength:
            raise InputError(f"--compressive-strength = {self.compressive_strength:g}: must be > the tensile "
                             f"strength {self.tensile_strength:g}")
