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
    slip:    F_t = k_t (delta_t - s_p),  |F_t| <= (1 - <u_r>/h_r) tau A_k   (elastic-plastic, s_p the plastic slip,
             tau from its accumulated magnitude S by `slip_strength`, so that monotonic slip follows tau(s); the
             ribs, of height h_r, interlock less as the concrete moves off the bar)
    tau(s) = tau_max (s <= s_2), falling linearly to 0.4 tau_max at s_3, then 0.4 tau_max
             (fib Model Code 2010 Eq. 6.1-1 and Table 6.1-1, pull-out failure, good bond: s_2 = 2 mm, s_3 the clear
             rib spacing; its rising branch tau_max (s/s_1)^0.4 is replaced by the secant k_t = tau_max A_k / s_1)
    force on the sphere  -(F_t t + F_n);  on the nodes  (1 - s) and s times  +(F_t t + F_n), and the couple that
             the energy's dependence on t gives, -/+ (I - t t)(F_t delta - delta_t F_n) / L on b / a

A bond whose opening reaches the rib height h_r has lost the bar (the cover has spalled off): it is broken, and
from then on acts as the DE law's broken links do, in radial compression only (F_r = k_n min(u_r, 0): the
concrete still bears on the bar) with Coulomb friction along the bar, |F_t| <= tan(phi_c) |F_r|, and nothing
around it. Splitting of the concrete itself is the DE links' business; the bond's radial tension only holds the
concrete on the bar until the gap opens (a gap of f_t R / E_DE, a tenth of a micrometre: the size of the elastic
strains around a loaded bar, which must not undo the bond). The bond area A_k = pi d L / N_b shares the bar's
surface over its N_b bonds, so the pull-out capacity of a bar bonded over a length L is tau_max pi d L (a closed
form the tests check). k_n = E_DE A_k / R_j (a link of the DE law over the sphere's radius); f_t and zeta are the
DE law's. Small rotations: delta_0 is kept in the global frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from femdem.dem.laws.hentz import normal_force
from femdem.errors import InputError

INTACT = 0
BROKEN = 1

#: Model Code 2010 (Table 6.1-1, pull-out): tau_bf / tau_max, the residual bond stress after the ribs have sheared
RESIDUAL = 0.4


@dataclass(frozen=True)
class BondParams:
    """Bond between the bars and the concrete spheres (SI units).

    strength : tau_max [Pa]; None: 2.5 sqrt(f_cm / 1 MPa) MPa, the fib Model Code 2010 value for ribbed bars, pull-out
        failure, good bond conditions (Table 6.1-1), from the concrete's mean compressive strength
    slip : s_1 [m], the slip at tau_max (Model Code 2010, pull-out: 1.0 mm)
    plateau_slip : s_2 [m], the end of the plateau at tau_max (Model Code 2010, pull-out: 2.0 mm)
    rib_spacing : s_3 / d, the clear rib spacing relative to the bar diameter, where the bond stress has fallen to
        0.4 tau_max (Model Code 2010: s_3 = c_clear; 0.6 d for ribbed bars, EN 10080 spacing 0.5-1.0 d)
    rib_height : h_r / d, the ribs' height relative to the bar diameter (the radial gap at which the bond is lost;
        0.07: EN 10080 / ISO 6935-2 ribs are 0.05-0.1 d high)
    gamma : a sphere is bonded when its centre lies within gamma (R_bar + R_j) of the bar's axis (None: the DE
        law's interaction range)
    """

    strength: float | None = None
    slip: float = 1.0e-3
    plateau_slip: float = 2.0e-3
    rib_spacing: float = 0.6
    rib_height: float = 0.07
    gamma: float | None = None

    def __post_init__(self):
        if self.strength is not None and not (self.strength > 0.0 and math.isfinite(self.strength)):
            raise InputError(f"reinforcement.bond.strength = {self.strength:g}: must be > 0")
        for name in ("slip", "rib_spacing", "rib_height"):
            value = getattr(self, name)
            if not (value > 0.0 and math.isfinite(value)):
                raise InputError(f"reinforcement.bond.{name} = {value:g}: must be > 0")
        if not self.plateau_slip >= self.slip:
            raise InputError(f"reinforcement.bond.plateau_slip = {self.plateau_slip:g}: must be ≥ "
                             f"reinforcement.bond.slip = {self.slip:g}")
        if self.gamma is not None and not self.gamma >= 1.0:
            raise InputError(f"reinforcement.bond.gamma = {self.gamma:g}: must be ≥ 1")

    def tau_max(self, compressive_strength: float) -> float:
        """tau_max [Pa] (the Model Code 2010 default from f_cm [Pa] when `strength` is None)."""
        if self.strength is not None:
            return self.strength
        return 2.5e6 * math.sqrt(compressive_strength / 1e6)

    def residual_slip(self, diameter: float) -> float:
        """s_3 [m] of a bar of `diameter`: the clear rib spacing, at least s_2."""
        return max(self.rib_spacing * diameter, self.plateau_slip)


@njit(cache=True, inline="always")
def slip_strength(S, s1, s2, s3):
    """tau / tau_max of the Model Code 2010 pull-out curve after an accumulated plastic slip S [m].

    Under monotonic slip the total slip is s = S + (tau / tau_max) s_1 (the elastic part k_t^-1 tau A_k), so on the
    descending branch tau(s) = 1 - c' (s - s_2) gives s = (S + s_1 + c s_2) / (1 + c), c = s_1 (1 - 0.4) / (s_3 - s_2):
    the bond follows tau(s) of the total slip, not of S + s_1.
    """
    if S + s1 <= s2:
        return 1.0
    if s3 <= s2:
        return RESIDUAL
    c = s1 * (1.0 - RESIDUAL) / (s3 - s2)
    s = (S + s1 + c * s2) / (1.0 + c)
    if s >= s3:
        return RESIDUAL
    return 1.0 - (1.0 - RESIDUAL) * (s - s2) / (s3 - s2)


@njit(cache=True)
def bond_forces(bond_sphere, bond_seg, bond_s, bond_d0, bond_kt, bond_kn, bond_cap, bond_ft, bond_gap, bond_s3,
                s1, s2, zeta, tan_c, seg_nodes, node_x, sphere_x, bond_state, bond_slip, bond_slip_sum, bond_kappa,
                sphere_f, node_f):
    """Bond forces, added to `sphere_f` and `node_f`; returns (the slip work of this step, the elastic energy of the
    bonds that broke in it) [J].

    bond_sphere, bond_seg : (k,) int64; bond_s : (k,) position on the segment in [0, 1]; bond_d0 : (k, 3) [m];
    bond_kt, bond_kn : (k,) [N/m]; bond_cap : (k,) tau_max A_k [N]; bond_ft : (k,) radial tensile limit [N];
    bond_gap : (k,) h_r, the opening at which the bond is lost [m]; bond_s3 : (k,) s_3 [m]; s1, s2 : [m];
    zeta : the softening ductility; tan_c : tan(phi_c), the friction of broken bonds; seg_nodes : (s, 2);
    node_x : (n, 3) bar nodes; sphere_x : (p, 3) spheres.
    Updated: bond_state (k,) int8, bond_slip (k,) s_p [m], bond_slip_sum (k,) accumulated |ds_p| [m],
    bond_kappa (k,) largest opening [m]. sphere_f (p, 3), node_f (n, 3) [N], added to.
    """
    work = 0.0
    released = 0.0
    for k in range(bond_sphere.shape[0]):
        j, a, b, s, t0, t1, t2, et, n0, n1, n2, opening, q0, q1, q2 = _kinematics(
            k, bond_sphere, bond_seg, bond_s, bond_d0, seg_nodes, node_x, sphere_x)
        d0, d1, d2 = n0, n1, n2                  # delta_n, for the tangent's term below
        if bond_state[k] != BROKEN:
            fr, kap, damage, broken = normal_force(opening, bond_kn[k], bond_ft[k], zeta, bond_kappa[k])
            bond_kappa[k] = kap
            if opening >= bond_gap[k]:
                bond_state[k] = BROKEN
                # the spring around the bar lets go: its energy is released
                released += 0.5 * bond_kn[k] * max(n0 * n0 + n1 * n1 + n2 * n2 - opening * opening, 0.0)
        if bond_state[k] == BROKEN:          # compression and friction only
            fr = bond_kn[k] * min(opening, 0.0)
            cap = tan_c * abs(fr)
            n0 = opening * q0                # no circumferential force
            n1 = opening * q1
            n2 = opening * q2
        else:
            cap = bond_cap[k] * (1.0 - max(opening, 0.0) / bond_gap[k]) * slip_strength(bond_slip_sum[k], s1, s2,
                                                                                        bond_s3[k])
        e_trial = et - bond_slip[k]
        ft = bond_kt[k] * e_trial
        if abs(ft) > cap:
            sgn = 1.0 if ft > 0.0 else -1.0
            new_slip = et - sgn * cap / bond_kt[k]
            bond_slip_sum[k] += abs(new_slip - bond_slip[k])
            bond_slip[k] = new_slip
            ft = sgn * cap
            # dissipated: the drop of the slip spring's energy from the trial state (cap |ds_p| at a constant cap,
            # and what a falling cap releases)
            work += 0.5 * bond_kt[k] * (e_trial * e_trial - (ft / bond_kt[k]) ** 2)
        # F_n = F_r e_r + k_n (delta_n - u_r e_r)
        fr -= bond_kn[k] * opening
        g0 = bond_kn[k] * n0 + fr * q0
        g1 = bond_kn[k] * n1 + fr * q1
        g2 = bond_kn[k] * n2 + fr * q2
        f0 = ft * t0 + g0
        f1 = ft * t1 + g1
        f2 = ft * t2 + g2
        sphere_f[j, 0] -= f0
        sphere_f[j, 1] -= f1
        sphere_f[j, 2] -= f2
        node_f[a, 0] += (1.0 - s) * f0
        node_f[a, 1] += (1.0 - s) * f1
        node_f[a, 2] += (1.0 - s) * f2
        node_f[b, 0] += s * f0
        node_f[b, 1] += s * f1
        node_f[b, 2] += s * f2
        # the energy depends on the tangent t too (delta_t = delta . t): dE/dt = F_t delta - delta_t F_n, whose part
        # across t turns the segment, (dE/dt)_perp / L on a and the opposite on b (without it an oblique pull
        # after a slip loses energy)
        inv_l = 1.0 / _length(node_x, a, b)
        m0 = (ft * d0 - et * g0) * inv_l
        m1 = (ft * d1 - et * g1) * inv_l
        m2 = (ft * d2 - et * g2) * inv_l
        node_f[a, 0] += m0
        node_f[a, 1] += m1
        node_f[a, 2] += m2
        node_f[b, 0] -= m0
        node_f[b, 1] -= m1
        node_f[b, 2] -= m2
    return work, released


@njit(cache=True, inline="always")
def _length(x, a, b):
    return math.sqrt((x[b, 0] - x[a, 0]) ** 2 + (x[b, 1] - x[a, 1]) ** 2 + (x[b, 2] - x[a, 2]) ** 2)


@njit(cache=True, inline="always")
def _kinematics(k, bond_sphere, bond_seg, bond_s, bond_d0, seg_nodes, node_x, sphere_x):
    """Bond k's sphere j, nodes a, b, position s, unit tangent t, slip delta_t, transverse part delta_n, opening
    u_r and radial direction e_r (module docstring)."""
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
    opening, q0, q1, q2 = _radial(r0, r1, r2, t0, t1, t2, n0, n1, n2)
    return j, a, b, s, t0, t1, t2, et, n0, n1, n2, opening, q0, q1, q2


@njit(cache=True, inline="always")
def _radial(r0, r1, r2, t0, t1, t2, n0, n1, n2):
    """(u_r, e_r): the opening delta_n . e_r and the unit radial direction e_r of offset r across tangent t (e_r =
    0 and u_r = 0 for a sphere on the axis, within round-off of |r|)."""
    rt = r0 * t0 + r1 * t1 + r2 * t2
    q0 = r0 - rt * t0
    q1 = r1 - rt * t1
    q2 = r2 - rt * t2
    qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    if qn <= 1e-12 * math.sqrt(r0 * r0 + r1 * r1 + r2 * r2):
        return 0.0, 0.0, 0.0, 0.0
    q0 /= qn
    q1 /= qn
    q2 /= qn
    return n0 * q0 + n1 * q1 + n2 * q2, q0, q1, q2


@njit(cache=True)
def bond_energy(bond_seg, bond_s, bond_d0, bond_sphere, bond_kt, bond_kn, bond_ft, zeta, seg_nodes, node_x,
                sphere_x, bond_state, bond_slip, bond_kappa):
    """Elastic energy of the bonds [J] (the kinematics of `bond_forces`): 1/2 k_t (delta_t - s_p)^2 along the bar,
    1/2 F_r u_r radially (the secant of the damaged law, as for the DE links; compression only once broken),
    1/2 k_n |delta_c|^2 around it (intact bonds)."""
    e = 0.0
    for k in range(bond_sphere.shape[0]):
        _, _, _, _, _, _, _, et, n0, n1, n2, opening, _, _, _ = _kinematics(
            k, bond_sphere, bond_seg, bond_s, bond_d0, seg_nodes, node_x, sphere_x)
        e += 0.5 * bond_kt[k] * (et - bond_slip[k]) ** 2
        if bond_state[k] == BROKEN:
            e += 0.5 * bond_kn[k] * min(opening, 0.0) ** 2
            continue
        fr, _, _, _ = normal_force(opening, bond_kn[k], bond_ft[k], zeta, bond_kappa[k])
        e += 0.5 * fr * opening + 0.5 * bond_kn[k] * max(n0 * n0 + n1 * n1 + n2 * n2 - opening * opening, 0.0)
    return e


@njit(cache=True)
def radial_damage_work(bond_kappa, bond_kn, bond_ft, zeta):
    """Energy the bonds' radial softening has dissipated [J]: for each bond, the area under the envelope up to its
    largest opening kappa less the secant's triangle there (1/2 T u_rupt once the envelope is passed)."""
    w = 0.0
    for k in range(bond_kappa.shape[0]):
        kap = bond_kappa[k]
        T = bond_ft[k]
        u_el = T / bond_kn[k]
        if kap <= u_el:
            continue
        u_r = u_el * (1.0 + zeta)
        if kap >= u_r:
            w += 0.5 * T * u_r
            continue
        env = T * (u_r - kap) / (u_r - u_el)
        area = 0.5 * T * u_el + 0.5 * (T + env) * (kap - u_el)
        w += area - 0.5 * env * kap
    return w
