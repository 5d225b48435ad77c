"""DEM force terms: the Hentz law over links and contacts, then a race-free gather per particle.

`interaction_forces` works on any interaction set (cohesive links, or contacts found during the run, which
are the same law with zero strength and state BROKEN from the start). It writes, per interaction, the
force on particle a and the vector ``c = D/(R_a+R_b) n x f_a``; the moments are then ``R_a c`` on a and
``R_b c`` on b, because the contact point divides the centre line in the ratio of the radii.
`gather_forces` sums them per particle through a CSR index, so the result does not depend on the thread
count (restarts and thread changes are bitwise reproducible).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from femdem.dem.laws.hentz import BROKEN, INTACT, cohesion_force, normal_envelope, normal_force
from femdem.dem.laws.rate import dif_cohesion, dif_tension
from femdem.dem.prefetch import PREFETCH_AHEAD, prefetch_row

STATUS_OK = 0
STATUS_NAN = 1

_CAP_MARGIN = 1.0 - 2.0**-50      # squared shear-cap test of the elastic fast path (see interaction_forces)
_TINY_FORCE = 1e-150               # [N] above it, F_max^2 is a normal float (no underflow in that test)


#: the link kernel is bound by the latency of its chain of dependent multiply-adds (one link is ~100 cycles of
#: dependent arithmetic and little memory traffic): letting LLVM fuse a * b + c into one FMA (and nothing else:
#: no reassociation, no finite-math assumptions) makes it 12-16 % faster. Results change at round-off level only
#: and stay deterministic and thread-count independent on a given CPU (a CPU without FMA rounds differently).
CONTRACT = {"contract"}


@njit(cache=True, inline="always")
def _elastic(un, kap, u_el, slip, cmax, rr, fs_max):
    """The elastic fast path's test of an intact link (see `interaction_forces`): within the elastic limit, no
    slip, inside the Mohr-Coulomb cap (on the squares, with the margin)."""
    return ((un <= u_el) & (kap <= u_el) & (slip == 0.0) & (cmax > _TINY_FORCE)
            & (rr <= fs_max * fs_max * _CAP_MARGIN))


@njit(parallel=True, cache=True, fastmath=CONTRACT)
def interaction_forces(pairs, d0, kn, ks, kr, fn_max, coh0, weight, tan_i, tan_c, zeta, slip_ratio,
                       x, v, omega, radius, dt,
                       state, kappa, slip, fs, normal, mr, rate, rate_law,
                       out_force, out_cross, status, moment_limit=False):
    """Hentz-law forces for every interaction (see `femdem.dem.laws.hentz`).

    Parameters (inputs)
    -------------------
    pairs : (m, 2) int64; d0, kn, ks, fn_max, coh0, weight : (m,) float64
    kr : (m,) rolling/twisting stiffness of the optional moment transfer [N m/rad], or an empty array when off
    tan_i, tan_c, zeta : scalars, tan(phi_i), tan(phi_c), softening ductility
    slip_ratio : scalar, s_f = slip_ratio * coh0 / ks (slip at which the cohesion is gone)
    x : (n, 3) positions at t; v, omega : (n, 3) at t - dt/2; radius : (n,); dt : time step

    Updated in place (state): state (m,) int8, kappa, slip (m,), fs (m, 3) shear force on a, normal (m, 3),
    mr (m, 3) transferred moment on a (intact links only; empty when the moment transfer is off)
    rate (m,) the strain rate of the rate-dependent strength [1/s], followed while the link is elastic and frozen at
    its first inelastic step (`femdem.dem.laws.rate`); empty when the strength is rate independent
    rate_law : scalar int, `femdem.dem.laws.rate.RATE_*` code (used when `rate` is not empty)
    moment_limit : bool, whether the transferred moment is bounded by the bond section's strength (below)

    Outputs: out_force (m, 3) force on a (weighted), out_cross (m, 3), status (1,) int64
    """
    m = pairs.shape[0]
    rolling = kr.shape[0] > 0
    rated = rate.shape[0] > 0
    for l in prange(m):
        a = pairs[l, 0]
        b = pairs[l, 1]
        if l + PREFETCH_AHEAD < m:              # particle b of a later link: a cache miss otherwise (a hint only)
            q = pairs[l + PREFETCH_AHEAD, 1]
            prefetch_row(x, q)
            prefetch_row(v, q)
            prefetch_row(omega, q)
            prefetch_row(radius, q)
        dx0 = x[b, 0] - x[a, 0]
        dx1 = x[b, 1] - x[a, 1]
        dx2 = x[b, 2] - x[a, 2]
        dist = np.sqrt(dx0 * dx0 + dx1 * dx1 + dx2 * dx2)
        n0 = dx0 / dist
        n1 = dx1 / dist
        n2 = dx2 / dist
        ra = radius[a]
        rb = radius[b]
        la = dist * ra / (ra + rb)
        lb = dist - la
        # rotate the stored shear force with the contact frame: tilt n_old -> n, then twist about n
        o0 = normal[l, 0]
        o1 = normal[l, 1]
        o2 = normal[l, 2]
        ax0 = o1 * n2 - o2 * n1
        ax1 = o2 * n0 - o0 * n2
        ax2 = o0 * n1 - o1 * n0
        tw = 0.5 * dt * (n0 * (omega[a, 0] + omega[b, 0]) + n1 * (omega[a, 1] + omega[b, 1])
                         + n2 * (omega[a, 2] + omega[b, 2]))
        ax0 += tw * n0
        ax1 += tw * n1
        ax2 += tw * n2
        s0 = fs[l, 0]
        s1 = fs[l, 1]
        s2 = fs[l, 2]
        r0 = s0 - (s1 * ax2 - s2 * ax1)
        r1 = s1 - (s2 * ax0 - s0 * ax2)
        r2 = s2 - (s0 * ax1 - s1 * ax0)
        # relative velocity of b with respect to a at the contact point
        w0 = (v[b, 0] - lb * (omega[b, 1] * n2 - omega[b, 2] * n1)) - (v[a, 0] + la * (omega[a, 1] * n2 - omega[a, 2] * n1))
        w1 = (v[b, 1] - lb * (omega[b, 2] * n0 - omega[b, 0] * n2)) - (v[a, 1] + la * (omega[a, 2] * n0 - omega[a, 0] * n2))
        w2 = (v[b, 2] - lb * (omega[b, 0] * n1 - omega[b, 1] * n0)) - (v[a, 2] + la * (omega[a, 0] * n1 - omega[a, 1] * n0))
        wn = w0 * n0 + w1 * n1 + w2 * n2
        r0 += ks[l] * dt * (w0 - wn * n0)
        r1 += ks[l] * dt * (w1 - wn * n1)
        r2 += ks[l] * dt * (w2 - wn * n2)
        rn = r0 * n0 + r1 * n1 + r2 * n2
        r0 -= rn * n0
        r1 -= rn * n1
        r2 -= rn * n2
        un = dist - d0[l]
        rr = r0 * r0 + r1 * r1 + r2 * r2
        kap = kappa[l]
        fmax = fn_max[l]
        cmax = coh0[l]
        u_el = fmax / kn[l]
        fn = kn[l] * un
        fs_max = cmax + tan_i * max(0.0, -fn)
        damage = 0.0
        elastic = (state[l] == INTACT) & _elastic(un, kap, u_el, slip[l], cmax, rr, fs_max)
        if rated and state[l] == INTACT:
            # the rate-dependent strength: the link's strain rate |w| / D_init while it is elastic (kappa within the
            # elastic limit of the rate it had, no plastic slip), frozen from its first inelastic step. A link
            # elastic at the static strengths is elastic at any rate (the factors are >= 1): its rate is taken
            # without the factors' powers (most links, most steps)
            now = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2) / d0[l]
            if elastic:
                rate[l] = now
            else:
                r_l = rate[l]
                if (kap <= dif_tension(r_l, rate_law) * u_el) & (slip[l] == 0.0):
                    r_l = now
                    rate[l] = now
                fmax *= dif_tension(r_l, rate_law)
                cmax *= dif_cohesion(r_l, rate_law)
                u_el = fmax / kn[l]
                fs_max = cmax + tan_i * max(0.0, -fn)
                elastic = _elastic(un, kap, u_el, slip[l], cmax, rr, fs_max)
        # elastic fast path (most links of a run, every link of the benchmark): an undamaged link without slip
        # that stays within the elastic limit U_el and inside the intact Mohr-Coulomb cap. There the law reduces
        # to F_n = K_n U_n, damage 0, cohesion C_0 S_int, no slip, no rupture, and kappa is the only history that
        # moves: the same numbers as the full law below, without its branches (`&` keeps this test branch-free,
        # so the random tension/compression and loading/unloading of the links cost no mispredicted branches).
        # The cap test |F_s| <= F_s,max is made on the squares with a margin, so no square root is taken on this
        # path: |F_s|^2 <= fl(fl(F_max^2) (1 - 2^-50)) < F_max^2 for F_max > 1e-150 (rounding errors of 2^-53
        # each), hence sqrt(|F_s|^2) <= F_max after rounding too; the rare links in the margin take the full law.
        if elastic:
            kappa[l] = un if (un >= kap) & (un > 0.0) else kap
        elif state[l] == INTACT:
            mag = np.sqrt(rr)
            fn, kappa[l], damage, broken = normal_force(un, kn[l], fmax, zeta, kap)
            slip_f = slip_ratio * cmax / ks[l] if ks[l] > 0.0 else 1.0
            fs_max = cohesion_force(cmax, damage, slip[l], slip_f) + tan_i * max(0.0, -fn)
            if mag > fs_max:
                if ks[l] > 0.0:
                    slip[l] += (mag - fs_max) / ks[l]
                scale = fs_max / mag
                r0 *= scale
                r1 *= scale
                r2 *= scale
            if broken or cohesion_force(cmax, damage, slip[l], slip_f) <= 0.0:
                state[l] = BROKEN
        else:
            mag = np.sqrt(rr)
            d_c = min(d0[l], ra + rb)
            if dist >= d_c:
                fn = 0.0
                r0 = 0.0
                r1 = 0.0
                r2 = 0.0
            else:
                fn = kn[l] * (dist - d_c)
                fs_max = -tan_c * fn
                if mag > fs_max:
                    scale = fs_max / mag
                    r0 *= scale
                    r1 *= scale
                    r2 *= scale
        if rolling:
            # elastic moment transfer (rolling and twisting resistance) on intact links, rotated like F_s
            if state[l] == INTACT:
                q0 = mr[l, 0]
                q1 = mr[l, 1]
                q2 = mr[l, 2]
                mr[l, 0] = q0 - (q1 * ax2 - q2 * ax1) + kr[l] * dt * (omega[b, 0] - omega[a, 0])
                mr[l, 1] = q1 - (q2 * ax0 - q0 * ax2) + kr[l] * dt * (omega[b, 1] - omega[a, 1])
                mr[l, 2] = q2 - (q0 * ax1 - q1 * ax0) + kr[l] * dt * (omega[b, 2] - omega[a, 2])
                if moment_limit:
                    # the bond section's bending strength with its normal force: the edge of a circular section
                    # of radius R_min reaches the tensile strength left, F_lim = F_max undamaged, else the
                    # envelope (1 - d) K_n kappa, when M R_min / I = F_lim / S - F_n / S, I = S R_min^2 / 4;
                    # beyond it the moment slips (plastic), as the shear force does at its cap. (With a rate-
                    # dependent strength an elastic link's bound takes the static F_max: its factor is only
                    # computed once the link leaves the elastic path.)
                    f_lim = fmax if damage == 0.0 else (1.0 - damage) * kn[l] * kappa[l]
                    cap = 0.25 * min(ra, rb) * max(0.0, f_lim - fn)
                    mm = mr[l, 0] * mr[l, 0] + mr[l, 1] * mr[l, 1] + mr[l, 2] * mr[l, 2]
                    if mm > cap * cap:
                        scale = cap / np.sqrt(mm)
                        mr[l, 0] *= scale
                        mr[l, 1] *= scale
                        mr[l, 2] *= scale
            else:
                mr[l, 0] = 0.0
                mr[l, 1] = 0.0
                mr[l, 2] = 0.0
        fs[l, 0] = r0
        fs[l, 1] = r1
        fs[l, 2] = r2
        normal[l, 0] = n0
        normal[l, 1] = n1
        normal[l, 2] = n2
        wgt = weight[l]
        f0 = wgt * (fn * n0 + r0)
        f1 = wgt * (fn * n1 + r1)
        f2 = wgt * (fn * n2 + r2)
        if not (np.isfinite(f0) and np.isfinite(f1) and np.isfinite(f2)):
            status[0] = STATUS_NAN
        out_force[l, 0] = f0
        out_force[l, 1] = f1
        out_force[l, 2] = f2
        arm = dist / (ra + rb)
        out_cross[l, 0] = arm * (n1 * f2 - n2 * f1)
        out_cross[l, 1] = arm * (n2 * f0 - n0 * f2)
        out_cross[l, 2] = arm * (n0 * f1 - n1 * f0)


@njit(cache=True, inline="always")
def particle_sum(p, start, entry, link_force, link_cross, link_moment, link_weight, rp):
    """Force and moment of particle p (radius rp) from its interactions, summed in CSR order.

    Returns (f0, f1, f2, t0, t1, t2); the sum order is fixed by the CSR index, not by the thread count.
    """
    rolling = link_moment.shape[0] > 0
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for s in range(start[p], start[p + 1]):
        e = entry[s]
        l = e >> 1
        if e & 1 == 0:
            f0 += link_force[l, 0]
            f1 += link_force[l, 1]
            f2 += link_force[l, 2]
        else:
            f0 -= link_force[l, 0]
            f1 -= link_force[l, 1]
            f2 -= link_force[l, 2]
        t0 += rp * link_cross[l, 0]
        t1 += rp * link_cross[l, 1]
        t2 += rp * link_cross[l, 2]
        if rolling:
            w = link_weight[l] if e & 1 == 0 else -link_weight[l]
            t0 += w * link_moment[l, 0]
            t1 += w * link_moment[l, 1]
            t2 += w * link_moment[l, 2]
    return f0, f1, f2, t0, t1, t2


@njit(parallel=True, cache=True)
def gather_forces(start, entry, link_force, link_cross, link_moment, link_weight, radius, force, torque):
    """Add per-interaction forces/moments to particles (force += ..., torque += ...), CSR order.

    link_moment : (m, 3) transferred moment on a (b gets the opposite), weighted by link_weight; empty when off
    """
    n = start.shape[0] - 1
    for p in prange(n):
        f0, f1, f2, t0, t1, t2 = particle_sum(p, start, entry, link_force, link_cross, link_moment, link_weight,
                                              radius[p])
        force[p, 0] += f0
        force[p, 1] += f1
        force[p, 2] += f2
        torque[p, 0] += t0
        torque[p, 1] += t1
        torque[p, 2] += t2


@njit(cache=True)
def link_elastic_energy(state, kn, ks, kr, d0, pairs, x, fs, mr, weight, kappa, fn_limit, zeta):
    """Recoverable elastic energy of the intact links, the sum of w (K U_n^2/2 + |F_s|^2/(2 K_s) + |M|^2/(2 K_r)) [J].

    K is K_n in compression and up to the elastic limit U_el = fn_limit / K_n; once a link has softened (its
    history kappa past U_el) it is the damaged secant K_d = envelope(kappa) / kappa the link unloads along, so
    that K U_n^2/2 = F_n U_n/2 is what it gives back (the rest of the work that took it there is dissipated).
    fn_limit: the links' current tensile limits (`femdem.dem.laws.rate.tensile_limit`); zeta: the softening.
    """
    e = 0.0
    for l in range(pairs.shape[0]):
        if state[l] != INTACT:
            continue
        a = pairs[l, 0]
        b = pairs[l, 1]
        d = np.sqrt((x[b, 0] - x[a, 0]) ** 2 + (x[b, 1] - x[a, 1]) ** 2 + (x[b, 2] - x[a, 2]) ** 2)
        un = d - d0[l]
        k = kn[l]
        if un > 0.0 and kappa[l] * kn[l] > fn_limit[l]:
            k = normal_envelope(kappa[l], kn[l], fn_limit[l], zeta) / kappa[l]
        e += weight[l] * 0.5 * k * un * un
        if ks[l] > 0.0:
            e += weight[l] * 0.5 * (fs[l, 0] ** 2 + fs[l, 1] ** 2 + fs[l, 2] ** 2) / ks[l]
        if kr.shape[0] > 0 and kr[l] > 0.0:
            e += weight[l] * 0.5 * (mr[l, 0] ** 2 + mr[l, 1] ** 2 + mr[l, 2] ** 2) / kr[l]
    return e


def links_elastic_energy(model, state, rows: slice = slice(None)) -> float:
    """`link_elastic_energy` of the links `rows` of a DEMModel at a DEMState [J] (the current tensile limits
    from the links' frozen strain rates)."""
    from femdem.dem.laws.rate import tensile_limit

    m, s = model, state
    mr = s.link_mr[rows] if len(s.link_mr) else s.link_mr
    kr = m.link_kr[rows] if len(m.link_kr) else m.link_kr
    rate = s.link_rate[rows] if len(s.link_rate) else s.link_rate
    limit = np.ascontiguousarray(tensile_limit(m.link_fn_max[rows], rate, m.params.rate_dependence), np.float64)
    return float(link_elastic_energy(s.link_state[rows], m.link_kn[rows], m.link_ks[rows], kr, m.link_d0[rows],
                                     np.ascontiguousarray(m.link_pairs[rows]), s.particle_x, s.link_fs[rows], mr,
                                     m.link_weight[rows], s.link_kappa[rows], limit, float(m.params.softening)))
