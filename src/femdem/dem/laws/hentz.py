r"""Hentz-type cohesive link law for concrete (Hentz, Daudeville & Donzé 2004).

Sources: S. Hentz, L. Daudeville, F.V. Donzé, *Identification and validation of a discrete element model
for concrete*, J. Eng. Mech. 130(6) (2004) 709-719, doi:10.1061/(ASCE)0733-9399(2004)130:6(709); the
seed paper (Frangin, Marin & Daudeville 2006) §2.2; the modified Mohr-Coulomb structure as in YADE's
JCFpm law (same Donzé lineage). See ``docs/dem-law.md`` for the full statement and ``docs/symbols.md``
for the symbols.

Sign convention: unit normal ``n`` from a to b; normal displacement and force **positive in tension**.

Stiffness (per link, computed once at t = 0)::

    S_int = pi min(R_a, R_b)^2            interaction surface                     [m^2]
    K_n   = E_DE S_int / D_init           normal stiffness                        [N/m]
    K_s   = alpha K_n                     shear stiffness (alpha = stiffness_ratio)

Normal law (U_n = D - D_init, kappa = max U_n reached)::

    U_el   = T / K_n,   T = t S_int       elastic limit in tension
    U_rupt = U_el (1 + zeta)              rupture; softening slope -K_n / zeta
    envelope F(U) = K_n U                 for U <= U_el
                    T (U_rupt - U)/(U_rupt - U_el)   for U_el < U < U_rupt
    U >= kappa (loading):  F = envelope(U), kappa <- U
    0 < U < kappa (unloading/reloading): F = K_d U along the damaged secant K_d = envelope(kappa)/kappa
    U <= 0: F = K_n U (the crack closes, compression is elastic with the full stiffness)
    damage  D_n = 1 - K_d/K_n;  broken when kappa >= U_rupt

Shear (incremental, the stored force is rotated with the contact frame each step)::

    F_s <- F_s + K_s dU_s                  (force on a; dU_s the tangential relative displacement of b)
    intact:  |F_s| <= F_s,max = C S_int + tan(phi_i) <-F_n>,
             C = C_0 (1 - D_n)(1 - s_p / s_f)   cohesion softened by tensile damage and plastic slip
    broken:  F_n = min(0, K_n (D - D_c)),  D_c = min(D_init, R_a + R_b);  |F_s| <= tan(phi_c) <-F_n>

Optional moment transfer (after the 3SR moment-transfer law, Omar & Daudeville; physics-notes §1.2): an intact
link also carries a moment M on a (-M on b), incremented by K_r dt (omega_b - omega_a) and rotated with the
frame, K_r = beta_r K_n R_a R_b; it is elastic and lost when the link breaks. Free rotations (beta_r = 0) saturate
the ratio f_c/f_t of the specimen near 8 with gamma = 1.5 (docs/calibration.md); the moment transfer raises it.

Cohesion softening rule (our choice, documented in ``docs/dem-law.md``): past the Mohr-Coulomb limit the
shear force returns radially and the plastic slip s_p accumulates; the cohesion falls linearly to zero at
s_f = zeta_s C_0 S_int / K_s, with zeta_s = zeta (the same ductility as in tension) unless ``shear_softening``
sets it apart (a long tensile softening for a concrete's fracture energy without a ductile shear branch, which
raises f_c: docs/fracture.md), so the shear branch dissipates
a finite energy ½ C_0 S_int s_f instead of breaking the link at the first yield (JCFpm), which makes
compression failure unrealistically brittle, or never (which lets sheared links carry cohesion forever).
The link is broken when the cohesion reaches zero or the normal displacement reaches U_rupt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from femdem.errors import InputError

INTACT = 0
BROKEN = 1


@dataclass(frozen=True)
class HentzParams:
    """Micro parameters of the Hentz link law (SI units).

    Attributes
    ----------
    young_de : float
        E_DE, the contact modulus [Pa] (not the macroscopic Young's modulus).
    stiffness_ratio : float
        alpha = K_s / K_n [-] (sets the macroscopic Poisson ratio).
    tensile_strength : float
        t, local tensile strength [Pa]; the link force limit is t S_int.
    cohesion : float
        C_0, local cohesion [Pa].
    friction_angle : float
        phi_i, internal friction angle of intact links [rad].
    contact_friction_angle : float
        phi_c, friction angle of broken links and new contacts [rad].
    softening : float
        zeta, softening ductility [-]: rupture at (1 + zeta) times the elastic limit.
    gamma : float
        Interaction range [-], >= 1: a link joins a and b at t = 0 when gamma (R_a + R_b) >= D_ab.
    rolling_stiffness : float
        beta_r [-] of the optional moment transfer (rolling and twisting resistance) of intact links,
        K_r = beta_r K_n R_a R_b [N m/rad]; 0 (default) leaves the rotations free as in Hentz 2004.
    surface_factor : float
        c [-], >= 1: a link between two spheres of a free-surface layer stands for c times its section (stiffnesses
        and strengths), for the band of material the layer lacks (`femdem.dem.surface`); 1 (default): off.
    shear_softening : float or None
        zeta_s [-], the shear branch's ductility: the cohesion is gone at a plastic slip zeta_s C_0 S_int / K_s;
        None (default): zeta_s = zeta.
    rate_dependence : str
        ``"off"`` (default: the rate-independent law), ``"mc2010"`` or ``"mc2010-low"``: t and C_0 grow with the
        link's strain rate as the fib Model Code 2010's dynamic increase factors (`femdem.dem.laws.rate`).
    moment_limit : bool
        False (default): the moment transfer is elastic up to the link's rupture. True: it is bounded by the bond
        section's bending strength with the normal force it carries, |M| <= (R_min / 4) max(0, F_lim - F_n)
        (`femdem.dem.forces.interaction_forces`): a link at its tensile envelope or past it carries no moment, a
        compressed one up to R_min / 4 times its compression plus its remaining strength.
    """

    young_de: float
    stiffness_ratio: float
    tensile_strength: float
    cohesion: float
    friction_angle: float = math.radians(30.0)
    contact_friction_angle: float = math.radians(30.0)
    softening: float = 5.0
    gamma: float = 1.5
    rolling_stiffness: float = 0.0
    surface_factor: float = 1.0
    rate_dependence: str = "off"
    shear_softening: float | None = None
    moment_limit: bool = False

    @property
    def shear_ductility(self) -> float:
        """zeta_s: `shear_softening`, else `softening`."""
        return self.softening if self.shear_softening is None else self.shear_softening

    def __post_init__(self):
        from femdem.dem.laws.rate import RATE_LAWS

        if self.rate_dependence not in RATE_LAWS:
            raise InputError(f"dem.rate_dependence = {self.rate_dependence!r}: must be one of "
                             + ", ".join(repr(v) for v in RATE_LAWS))
        checks = [
            ("young_de", self.young_de > 0, "must be > 0"),
            ("stiffness_ratio", 0 <= self.stiffness_ratio <= 1.0, "must be in [0, 1]"),
            ("tensile_strength", self.tensile_strength > 0, "must be > 0"),
            ("cohesion", self.cohesion > 0, "must be > 0"),
            ("friction_angle", 0 <= self.friction_angle < math.pi / 2, "must be in [0, pi/2) rad"),
            ("contact_friction_angle", 0 <= self.contact_friction_angle < math.pi / 2, "must be in [0, pi/2) rad"),
            ("softening", self.softening > 0, "must be > 0"),
            ("shear_softening", self.shear_softening is None or 0 < self.shear_softening < math.inf,
             "must be > 0 and finite"),
            ("gamma", self.gamma >= 1.0, "must be >= 1"),
            ("rolling_stiffness", self.rolling_stiffness >= 0.0, "must be >= 0"),
            ("surface_factor", 1.0 <= self.surface_factor < math.inf, "must be >= 1 and finite"),
        ]
        for name, ok, rule in checks:
            value = getattr(self, name)
            if not ok or value != value:
                raise InputError(f"dem.{name} = {value:g}: {rule}")


@njit(cache=True, inline="always")
def normal_envelope(un, kn, fn_max, zeta):
    """Tensile envelope force at normal displacement un >= 0 [N]."""
    u_el = fn_max / kn
    if un <= u_el:
        return kn * un
    u_rupt = u_el * (1.0 + zeta)
    if un >= u_rupt:
        return 0.0
    return fn_max * (u_rupt - un) / (u_rupt - u_el)


@njit(cache=True, inline="always")
def normal_force(un, kn, fn_max, zeta, kappa):
    """Normal force of an intact link (tension positive) and the updated history kappa.

    Returns (fn, kappa_new, damage, broken_flag).
    """
    u_el = fn_max / kn
    u_rupt = u_el * (1.0 + zeta)
    if un <= 0.0:
        fn = kn * un
    elif un >= kappa:
        kappa = un
        fn = normal_envelope(un, kn, fn_max, zeta)
    elif kappa <= u_el:
        fn = kn * un
    else:
        fn = normal_envelope(kappa, kn, fn_max, zeta) / kappa * un
    if kappa <= u_el:
        damage = 0.0
    elif kappa >= u_rupt:
        damage = 1.0
    else:
        damage = 1.0 - normal_envelope(kappa, kn, fn_max, zeta) / (kn * kappa)
    broken = kappa >= u_rupt
    return fn, kappa, damage, broken


@njit(cache=True, inline="always")
def cohesion_force(coh0, damage, slip, slip_f):
    """Current cohesion force C S_int [N] after tensile damage and plastic slip."""
    soft = 1.0 - slip / slip_f
    if soft < 0.0:
        soft = 0.0
    return coh0 * (1.0 - damage) * soft
