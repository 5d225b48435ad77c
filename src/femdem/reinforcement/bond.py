r"""Steel-concrete bond in the DE region: a spring between a concrete sphere and a point of a bar segment.

Bond k joins sphere j to the point p = (1 - s) x_a + s x_b of segment (a, b) (s fixed, the projection of the
sphere's centre on the segment at t = 0). With the reference offset delta_0 = X_j - P and the current unit tangent
t = (x_b - x_a) / |x_b - x_a|::

    delta   = (x_j - p) - delta_0                      relative displacement of the sphere          [m]
    delta_t = delta . t,    delta_n = delta - delta_t t  slip along the bar, radial/transverse part
    radial:  u_r = delta_n . e_r (e_r: the unit radial direction from the axis to the sphere, u_r > 0 opening);
             F_r = the DE law's normal force of u_r (`femdem.dem.laws.hentz.normal_force`: elastic k_n to f_t A_k,
             softening to zero at (1 + zeta) times the elastic opening, secant unloading, elastic in compression;
             past that the gap carries no tension); the circumferential rest of delta_n elastic, k_n
    slip:    F_t = k_t (delta_t - s_p),  |F_t| <= (1 - <u_r>/h_r) F_b,  F_b = tau_max A_k (elastic-perfectly plastic,
             s_p the slip): the ribs (height h_r) interlock less as the concrete moves off the bar
    force on the sphere  -(F_t t + F_n);  on the nodes  (1 - s) and s times  +(F_t t + F_n)

A bond whose opening reaches the rib height h_r has lost the bar (the cover has spalled off): it is broken, and
from then on acts as the DE law's broken links do, in radial compression only (F_r = k_n min(u_r, 0): the
concrete still bears on the bar) with Coulomb friction along the bar, |F_t| <= tan(phi_c) |F_r|, and nothing
around it. Splitting of the concrete itself is the DE links' business; the bond's radial tension only holds the
concrete on the bar until the gap opens (a gap of f_t R / E_DE, a tenth of a micrometre: the size of the
elastic strains around a loaded bar, which must not undo the bond). The bond area A_k = pi d L / N_b shares the bar's
surface over its N_b bonds, so the pull-out capacity of a bar bonded over a length L is tau_max pi d L
(a closed form the tests check). Parameters (`BondParams`): tau_max and the slip s_1 at which it is reached
(k_t = tau_max A_k / s_1: the secant of the fib Model Code 2010 bond-slip curve, §6.1.1, at its peak), k_n =
E_DE A_k / R_j (a link of the DE law over the sphere's radius), f_t the DE law's tensile strength.
Small rotations: delta_0 is kept in the global frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from femdem.dem.laws.hentz import normal_force
from femdem.errors import InputError

INTACT = 0
BROKEN = 1


@dataclass(frozen=True)
class BondParams:
    """Bond between the bars and the concrete spheres (SI units).

    strength : tau_max [Pa]; None: 2.0 sqrt(f_c / 1 MPa) MPa, the fib Model Code 2010 value for ribbed bars in
        unconfined concrete with good bond conditions (Table 6.1-1), from the concrete's compressive strength
    slip : s_1 [m], the slip at tau_max (Model Code 2010, unconfined: 0.6 mm)
    rib_height : h_r / d, the ribs' height relative to the bar diameter (the radial gap at which the bond is lost;
        0.07: ribbed bars, EN 10080 / ISO 6935-2 ribs are 0.05-0.1 d high)
    gamma : a sphere is bonded when its centre lies within gamma (R_bar + R_j) of the bar's axis (None: the DE
        law's interaction range)
    """

    strength: float | None = None
    slip: float = 0.6e-3
    rib_height: float = 0.07
    gamma: float | None = None

    def __post_init__(self):
        if self.strength is not None and not (self.strength > 0.0 and math.isfinite(self.strength)):
            raise InputError(f"reinforcement.bond.strength = {self.strength:g}: must be > 0")
        if not (self.slip > 0.0 and math.isfinite(self.slip)):
            raise InputError(f"reinforcement.bond.slip = {self.slip:g}: must be > 0")
        if not (self.rib_height > 0.0 and math.isfinite(self.rib_height)):
            raise InputError(f"reinforcement.bond.rib_height = {self.rib_height:g}: must be > 0")
        if self.gamma is not None and not self.gamma >= 1.0:
            raise InputError(f"reinforcement.bond.gamma = {self.gamma:g}: must be ≥ 1")

    def tau_max(self, compressive_strength: float) -> float:
        """tau_max [Pa] (the Model Code 2010 default from f_c [Pa] when `strength` is None)."""
        if self.strength is not None:
            return self.strength
        return 2.0e6 * math.sqrt(compressive_strength / 1e6)


@njit(cache=True)
def bond_forces(bond_sphere, bond_seg, bond_s, bond_d0, bond_kt, bond_kn, bond_cap, bond_ft, bond_gap, zeta, tan_c,
                seg_nodes, node_x, sphere_x, bond_state, bond_slip, bond_kappa, sphere_f, node_f):
    """Bond forces, added to `sphere_f` and `node_f`; returns the slip work of this step [J].

    bond_sphere, bond_seg : (k,) int64; bond_s : (k,) position on the segment in [0, 1]; bond_d0 : (k, 3) [m];
    bond_kt, bond_kn : (k,) [N/m]; bond_cap : (k,) F_b [N]; bond_ft : (k,) radial tensile limit [N];
    bond_gap : (k,) h_r, the opening at which the bond is lost [m]; zeta : the
    softening ductility; tan_c : tan(phi_c), the friction of broken bonds; seg_nodes : (s, 2); node_x : (n, 3) bar
    nodes; sphere_x : (p, 3) spheres.
    Updated: bond_state (k,) int8, bond_slip (k,) s_p [m], bond_kappa (k,) largest opening [m].
    sphere_f (p, 3), node_f (n, 3) [N], added to.
    """
    work = 0.0
    for k in range(bond_sphere.shape[0]):
        j = bond_sphere[k]
        a = seg_nodes[bond_seg[k], 0]
        b = seg_nodes[bond_seg[k], 1]
        s = bond_s[k]
        t0 = node_x[b, 0] - node_x[a, 0]
        t1 = node_x[b, 1] - node_x[a, 1]
        t2 = node_x[b, 2] - node_x[a, 2]
        inv = 1.0 / math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0 *= inv
        t1 *= inv
        t2 *= inv
        r0 = sphere_x[j, 0] - ((1.0 - s) * node_x[a, 0] + s * node_x[b, 0])
        r1 = sphere_x[j, 1] - ((1.0 - s) * node_x[a, 1] + s * node_x[b, 1])
        r2 = sphere_x[j, 2] - ((1.0 - s) * node_x[a, 2] + s * node_x[b, 2])
        e0 = r0 - bond_d0[k, 0]
        e1 = r1 - bond_d0[k, 1]
        e2 = r2 - bond_d0[k, 2]
        et = e0 * t0 + e1 * t1 + e2 * t2
        n0 = e0 - et * t0
        n1 = e1 - et * t1
        n2 = e2 - et * t2
        # radial opening: delta_n along the sphere's current radial direction (its offset minus the axial part)
        rt = r0 * t0 + r1 * t1 + r2 * t2
        q0 = r0 - rt * t0
        q1 = r1 - rt * t1
        q2 = r2 - rt * t2
        qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        if qn > 0.0:
            q0 /= qn
            q1 /= qn
            q2 /= qn
        opening = n0 * q0 + n1 * q1 + n2 * q2
        if bond_state[k] != BROKEN:
            fr, kap, damage, broken = normal_force(opening, bond_kn[k], bond_ft[k], zeta, bond_kappa[k])
            bond_kappa[k] = kap
            if opening >= bond_gap[k]:
                bond_state[k] = BROKEN
        if bond_state[k] == BROKEN:          # compression and friction only
            fr = bond_kn[k] * min(opening, 0.0)
            cap = tan_c * abs(fr)
            n0 = opening * q0                # no circumferential force
            n1 = opening * q1
            n2 = opening * q2
        else:
            cap = bond_cap[k] * (1.0 - max(opening, 0.0) / bond_gap[k])
        ft = bond_kt[k] * (et - bond_slip[k])
        if abs(ft) > cap:
            sgn = 1.0 if ft > 0.0 else -1.0
            new_slip = et - sgn * cap / bond_kt[k]
            work += cap * abs(new_slip - bond_slip[k])
            bond_slip[k] = new_slip
            ft = sgn * cap
        # F_n = F_r e_r + k_n (delta_n - u_r e_r)
        fr -= bond_kn[k] * opening
        f0 = ft * t0 + bond_kn[k] * n0 + fr * q0
        f1 = ft * t1 + bond_kn[k] * n1 + fr * q1
        f2 = ft * t2 + bond_kn[k] * n2 + fr * q2
        sphere_f[j, 0] -= f0
        sphere_f[j, 1] -= f1
        sphere_f[j, 2] -= f2
        node_f[a, 0] += (1.0 - s) * f0
        node_f[a, 1] += (1.0 - s) * f1
        node_f[a, 2] += (1.0 - s) * f2
        node_f[b, 0] += s * f0
        node_f[b, 1] += s * f1
        node_f[b, 2] += s * f2
    return work


@njit(cache=True)
def bond_energy(bond_seg, bond_s, bond_d0, bond_sphere, bond_kt, bond_kn, seg_nodes, node_x, sphere_x,
                bond_state, bond_slip):
    """Elastic energy of the intact bonds [J] (same kinematics as `bond_forces`; broken bonds, which carry
    contact forces only, are left out)."""
    e = 0.0
    for k in range(bond_sphere.shape[0]):
        if bond_state[k] == BROKEN:
            continue
        j = bond_sphere[k]
        a = seg_nodes[bond_seg[k], 0]
        b = seg_nodes[bond_seg[k], 1]
        s = bond_s[k]
        t0 = node_x[b, 0] - node_x[a, 0]
        t1 = node_x[b, 1] - node_x[a, 1]
        t2 = node_x[b, 2] - node_x[a, 2]
        inv = 1.0 / math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        e0 = sphere_x[j, 0] - ((1.0 - s) * node_x[a, 0] + s * node_x[b, 0]) - bond_d0[k, 0]
        e1 = sphere_x[j, 1] - ((1.0 - s) * node_x[a, 1] + s * node_x[b, 1]) - bond_d0[k, 1]
        e2 = sphere_x[j, 2] - ((1.0 - s) * node_x[a, 2] + s * node_x[b, 2]) - bond_d0[k, 2]
        et = (e0 * t0 + e1 * t1 + e2 * t2) * inv
        en2 = e0 * e0 + e1 * e1 + e2 * e2 - et * et
        e += 0.5 * bond_kt[k] * (et - bond_slip[k]) ** 2 + 0.5 * bond_kn[k] * max(en2, 0.0)
    return e
