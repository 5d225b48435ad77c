r"""Reinforcing steel: a bar segment (2-node truss) with an elastic-plastic law, isotropic linear hardening and
rupture.

A segment joins bar nodes a and b (reference length L_0, section A = pi d^2 / 4). Its strain is the engineering
strain of its current length (so a rigid rotation strains nothing), its stress the 1D return map of an
elastic-plastic law with isotropic linear hardening (Simo & Hughes, *Computational Inelasticity*, 1998, Box 1.4)::

    eps = |x_b - x_a| / L_0 - 1
    sigma_tr = E (eps - eps_p),     f = |sigma_tr| - (f_y + H q)
    f <= 0:  sigma = sigma_tr
    f > 0:   dq = f / (E + H),  eps_p += dq sign(sigma_tr),  q += dq,  sigma = sigma_tr - E dq sign(sigma_tr)
    eps >= eps_u (tension): the segment breaks and carries nothing from then on

(q: the accumulated plastic strain). The force on a is sigma A t, t = (x_b - x_a) / |x_b - x_a| (positive in
tension: it pulls a towards b), on b the opposite. The plastic work of a step is sigma_{n+1} dq A L_0 (the
backward-Euler rate). No bending and no buckling: a bar carries axial force only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from femdem.errors import InputError

INTACT = 0
BROKEN = 1


@dataclass(frozen=True)
class SteelParams:
    """Reinforcing steel (SI units). Defaults: a B500B bar (EN 1992-1-1 Annex C class B: f_yk = 500 MPa,
    ε_uk ≥ 5 %; E_s = 200 GPa, EN 1992-1-1 §3.2.7(4); density 7850 kg/m³)."""

    young: float = 200e9          # E_s [Pa]
    yield_strength: float = 500e6  # f_y [Pa]
    hardening: float = 2e9        # H, the plastic tangent modulus [Pa] (1 % of E_s)
    rupture_strain: float = 0.075  # eps_u, total engineering strain at rupture [-]
    density: float = 7850.0       # [kg/m^3]

    def __post_init__(self):
        for name in ("young", "yield_strength", "rupture_strain", "density"):
            value = getattr(self, name)
            if not (value > 0.0 and math.isfinite(value)):
                raise InputError(f"reinforcement.steel.{name} = {value:g}: must be > 0")
        if not 0.0 <= self.hardening < self.young:
            raise InputError(f"reinforcement.steel.hardening = {self.hardening:g}: must be in [0, young)")
        if self.rupture_strain <= self.yield_strength / self.young:
            raise InputError(f"reinforcement.steel.rupture_strain = {self.rupture_strain:g}: must exceed the yield "
                             f"strain yield_strength / young = {self.yield_strength / self.young:.4g}")

    @property
    def wave_speed(self) -> float:
        """sqrt(E / rho) [m/s], the bar wave speed."""
        return math.sqrt(self.young / self.density)


@njit(cache=True)
def segment_forces(seg_nodes, seg_l0, seg_area, E, fy, H, eps_u, node_x,
                   seg_state, seg_eps_p, seg_q, seg_stress, node_f):
    """Axial forces of every segment, added to `node_f`; returns (the plastic work of this step, the elastic
    energy released by the segments that broke in it) [J].

    seg_nodes : (s, 2) int64; seg_l0, seg_area : (s,) [m], [m^2]; E, fy, H, eps_u : the steel law (scalars);
    node_x : (n, 3) bar node positions [m]. Updated: seg_state (s,) int8, seg_eps_p, seg_q (s,) [-],
    seg_stress (s,) [Pa]. node_f : (n, 3) [N], added to.
    """
    work = 0.0
    released = 0.0
    for s in range(seg_nodes.shape[0]):
        if seg_state[s] == BROKEN:
            seg_stress[s] = 0.0
            continue
        a = seg_nodes[s, 0]
        b = seg_nodes[s, 1]
        d0 = node_x[b, 0] - node_x[a, 0]
        d1 = node_x[b, 1] - node_x[a, 1]
        d2 = node_x[b, 2] - node_x[a, 2]
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        eps = length / seg_l0[s] - 1.0
        if eps >= eps_u:
            seg_state[s] = BROKEN
            released += 0.5 * seg_stress[s] ** 2 / E * seg_area[s] * seg_l0[s]
            seg_stress[s] = 0.0
            continue
        sig = E * (eps - seg_eps_p[s])
        f = abs(sig) - (fy + H * seg_q[s])
        if f > 0.0:
            dq = f / (E + H)
            sgn = 1.0 if sig > 0.0 else -1.0
            seg_eps_p[s] += sgn * dq
            seg_q[s] += dq
            sig -= sgn * E * dq
            work += abs(sig) * dq * seg_area[s] * seg_l0[s]
        seg_stress[s] = sig
        fa = sig * seg_area[s] / length
        node_f[a, 0] += fa * d0
        node_f[a, 1] += fa * d1
        node_f[a, 2] += fa * d2
        node_f[b, 0] -= fa * d0
        node_f[b, 1] -= fa * d1
        node_f[b, 2] -= fa * d2
    return work, released
