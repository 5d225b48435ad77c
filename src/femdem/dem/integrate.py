"""Central-difference (leapfrog) update of sphere translations and rotations.

    v(t+dt/2) = v(t-dt/2) + dt F(t)/m,   x(t+dt) = x(t) + dt v(t+dt/2)
    w(t+dt/2) = w(t-dt/2) + dt T(t)/I,   theta(t+dt) = theta(t) + dt w(t+dt/2)

Spheres have an isotropic inertia I = 2/5 m R^2, so there is no gyroscopic term. Cundall's local
non-viscous damping (quasi-static runs only) replaces each force component by
``F_k (1 - d sign(F_k v_k))`` (YADE NewtonIntegrator, d = 0.4 in its uniaxial example). Degrees of freedom
with a prescribed velocity take it and ignore their force.
"""

from __future__ import annotations

from numba import njit, prange


@njit(parallel=True, cache=True)
def leapfrog(mass, inertia, force, torque, damping, fixed, v_fixed, dt, x, v, omega, theta):
    """One step for all particles (x, v, omega, theta updated in place).

    fixed : (n, 3) bool, translation DOFs whose velocity is prescribed to v_fixed (n, 3)
    """
    n = x.shape[0]
    for i in prange(n):
        inv_m = 1.0 / mass[i]
        inv_i = 1.0 / inertia[i]
        for k in range(3):
            f = force[i, k]
            t = torque[i, k]
            if damping > 0.0:
                if f * v[i, k] > 0.0:
                    f *= 1.0 - damping
                elif f * v[i, k] < 0.0:
                    f *= 1.0 + damping
                if t * omega[i, k] > 0.0:
                    t *= 1.0 - damping
                elif t * omega[i, k] < 0.0:
                    t *= 1.0 + damping
            if fixed[i, k]:
                v[i, k] = v_fixed[i, k]
            else:
                v[i, k] += dt * f * inv_m
            x[i, k] += dt * v[i, k]
            omega[i, k] += dt * t * inv_i
            theta[i, k] += dt * omega[i, k]
