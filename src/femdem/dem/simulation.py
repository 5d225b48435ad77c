"""The explicit DEM step, one line per force term.

    forces at x(t):  external + links (Hentz law) + contacts (compression, friction)
    advance:         leapfrog (central differences) for translations and rotations
    contacts:        Verlet list rebuilt when a particle has moved more than the skin allows
"""

from __future__ import annotations

import numpy as np

from femdem.dem.contacts import build_contacts, empty_contacts, max_displacement_sq
from femdem.dem.forces import STATUS_OK, gather_forces, interaction_forces, links_elastic_energy
from femdem.dem.integrate import book_damping_work, gather_leapfrog, leapfrog
from femdem.dem.laws.rate import rate_law_code, tensile_limit
from femdem.dem.model import DEMModel, DEMState, initial_state
from femdem.errors import InputError, SimulationError
from femdem.dem.timestep import dem_critical_step, stable_step
from femdem.threads import threads_for

_NONE = np.zeros(0)          # contacts carry no moment transfer
_NONE3 = np.zeros((0, 3))


class DEMSolver:
    """Explicit dynamics of a DEM model.

    Parameters
    ----------
    model : DEMModel
    dt : time step [s]; default ``dt_safety`` times the critical step bound (`femdem.dem.timestep`)
    dt_safety : safety factor on the critical step
    damping : Cundall local damping coefficient d (0 for dynamics; ~0.4 for quasi-static tests)
    contacts : detect new contacts between unlinked spheres during the run
    contact_skin : Verlet skin relative to R_a + R_b
    particle_weight : (n,) bridging weights (1 - alpha) of the particles, default 1; a contact between unlinked
        spheres is weighted by the mean of both
    """

    def __init__(self, model: DEMModel, *, dt: float | None = None, dt_safety: float = 0.8, damping: float = 0.0,
                 contacts: bool = True, contact_skin: float = 0.1, state: DEMState | None = None,
                 particle_weight: np.ndarray | None = None):
        if not 0.0 <= damping < 1.0:
            raise InputError(f"dem.damping = {damping:g}: must be in [0, 1)")
        self.model = model
        self.state = state if state is not None else initial_state(model)
        self.dt_critical = dem_critical_step(model.link_pairs, model.link_kn, model.link_ks, model.particle_mass,
                                             link_weight=model.link_weight, link_kr=model.link_kr,
                                             particle_inertia=model.particle_inertia)
        if dt is None:
            dt = stable_step(self.dt_critical, dt_safety)
        elif dt > self.dt_critical:
            raise InputError(f"run.dt = {dt:g} s: must be <= the stable limit {self.dt_critical:.4g} s")
        self.dt = float(dt)
        self.damping = float(damping)
        n, m = model.n_particles, model.n_links
        if self.damping > 0.0 and len(self.state.particle_damping_work) != n:
            self.state.particle_damping_work = np.zeros(n)
        self.fixed = np.zeros((n, 3), np.bool_)
        self.v_fixed = np.zeros((n, 3))
        self.external_force = np.zeros((n, 3))
        self.force = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self._link_force = np.zeros((m, 3))
        self._link_cross = np.zeros((m, 3))
        self._status = np.zeros(1, np.int64)
        self._rate_law = rate_law_code(model.params.rate_dependence)
        self._disp_sq = np.zeros(n)
        self.detect_contacts = contacts
        self._work_items = n + m
        self._link_keys = np.sort(model.link_pairs[:, 0] * n + model.link_pairs[:, 1])
        self._particle_weight = (np.ones(n) if particle_weight is None
                                 else np.ascontiguousarray(particle_weight, dtype=np.float64))
        self.contact_skin = float(contact_skin)
        self._skin_abs = contact_skin * float(model.particle_radius.min())
        self.contacts = (self._build_contacts(None) if contacts else
                         empty_contacts(n, self.state.particle_x, contact_skin))

    # --- force terms -------------------------------------------------------------------------------
    def _interactions(self, pairs, d0, kn, ks, kr, fn_max, coh0, weight, state, kappa, slip, fs, normal, mr, rate,
                      out_f, out_c):
        p = self.model.params
        interaction_forces(pairs, d0, kn, ks, kr, fn_max, coh0, weight,
                           np.tan(p.friction_angle), np.tan(p.contact_friction_angle), p.softening, p.shear_ductility,
                           self.state.particle_x, self.state.particle_v, self.state.particle_omega,
                           self.model.particle_radius, self.dt, state, kappa, slip, fs, normal, mr, rate,
                           self._rate_law, out_f, out_c, self._status, p.moment_limit)

    @property
    def link_force(self) -> np.ndarray:
        """(m, 3) weighted force on particle a of every link at the last force computation [N]."""
        return self._link_force

    def _link_interactions(self):
        m, s = self.model, self.state
        self._interactions(m.link_pairs, m.link_d0, m.link_kn, m.link_ks, m.link_kr, m.link_fn_max, m.link_coh0,
                           m.link_weight, s.link_state, s.link_kappa, s.link_slip, s.link_fs, s.link_normal, s.link_mr,
                           s.link_rate, self._link_force, self._link_cross)

    def link_forces(self):
        m, s = self.model, self.state
        self._link_interactions()
        gather_forces(m.particle_link_start, m.particle_link_entry, self._link_force, self._link_cross, s.link_mr,
                      m.link_weight, m.particle_radius, self.force, self.torque)

    def _contact_interactions(self):
        c = self.contacts
        self._interactions(c.pairs, c.d0, c.kn, c.ks, _NONE, c.fn_max, c.coh0, c.weight, c.state, c.kappa, c.slip,
                           c.fs, c.normal, _NONE3, _NONE, c.force, c.cross)

    def contact_forces(self):
        c = self.contacts
        if c.n == 0:
            return
        self._contact_interactions()
        gather_forces(c.start, c.entry, c.force, c.cross, _NONE3, c.weight, self.model.particle_radius, self.force,
                      self.torque)

    def _compute_forces(self):
        self.force[:] = self.external_force
        self.torque[:] = 0.0
        self.link_forces()
        self.contact_forces()
        self._check_status()

    # --- the step ------------------------------------------------------------------------------------
    def _check_status(self):
        if self._status[0] != STATUS_OK:
            raise SimulationError(f"DEM: non-finite link force at step {self.state.step} (t = {self.state.time:.6g} s)")

    def step(self):
        """Advance one time step: `compute_forces`, `advance`, `update_contacts`, with the same numbers.

        The per-interaction forces are computed as in `compute_forces`; their sum per particle, the leapfrog and
        the Verlet-list check then run in one fused pass over the particles
        (`femdem.dem.integrate.gather_leapfrog`). ``force`` and ``torque`` hold the forces at t afterwards, as
        `compute_forces` leaves them.
        """
        with threads_for(self._work_items):
            self._step_interactions()
            self._step_particles()
            self._step_contacts()

    # the three parts of `step`, apart so that `femdem bench dem` can time each
    def _step_interactions(self):
        self._link_interactions()
        if self.contacts.n:
            self._contact_interactions()
        self._check_status()

    def _step_particles(self):
        m, s, c = self.model, self.state, self.contacts
        before = self._damped_velocities()
        gather_leapfrog(m.particle_link_start, m.particle_link_entry, self._link_force, self._link_cross, s.link_mr,
                        m.link_weight, c.start, c.entry, c.force, c.cross, _NONE3, c.weight, c.n > 0,
                        m.particle_radius, self.external_force, m.particle_mass, m.particle_inertia, self.damping,
                        self.fixed, self.v_fixed, self.dt, s.particle_x, s.particle_v, s.particle_omega,
                        s.particle_theta, c.x_build, self.force, self.torque, self._disp_sq)
        self._book_damping(before)
        s.time += self.dt
        s.step += 1

    def _step_contacts(self):
        if self.detect_contacts and self._disp_sq.max(initial=0.0) >= self._skin_abs**2:
            self.contacts = self._build_contacts(self.contacts)

    def compute_forces(self):
        """Total force and moment on every particle at the current positions."""
        with threads_for(self._work_items):
            self._compute_forces()

    def advance(self):
        """Central-difference update of positions and rotations with the last computed forces."""
        m, s = self.model, self.state
        before = self._damped_velocities()
        with threads_for(self._work_items):
            leapfrog(m.particle_mass, m.particle_inertia, self.force, self.torque, self.damping, self.fixed, self.v_fixed,
                     self.dt, s.particle_x, s.particle_v, s.particle_omega, s.particle_theta)
        self._book_damping(before)
        s.time += self.dt
        s.step += 1

    # --- the work of the local damping ---------------------------------------------------------------
    def _damped_velocities(self):
        """The velocities the damping sees (before the leapfrog), or None without damping."""
        s = self.state
        if self.damping == 0.0 or not len(s.particle_damping_work):
            return None
        return s.particle_v.copy(), s.particle_omega.copy()

    def _book_damping(self, before) -> None:
        """Add each sphere's damping work of the step just taken to ``state.particle_damping_work``: a degree of
        freedom under force F, damped to F (1 - d sign(F v_old)), loses d |F| sign(v_old) (v_old + v_new) / 2 dt
        (the damping force's work over the step as the leapfrog's kinetic energy changes with it: the books of a
        damped elastic block then balance to 0.3 % at d = 0.3, against 4 % with v_new alone); a held one: nothing."""
        if before is None:
            return
        s = self.state
        v0, w0 = before
        book_damping_work(self.force, self.torque, v0, w0, s.particle_v, s.particle_omega, self.fixed,
                          self.damping * self.dt, s.particle_damping_work)

    def damping_work(self) -> float:
        """The work of the local damping so far, all spheres [J] (0 without damping)."""
        return float(self.state.particle_damping_work.sum())

    def update_contacts(self):
        if self.detect_contacts and max_displacement_sq(self.state.particle_x, self.contacts.x_build) >= self._skin_abs**2:
            self.contacts = self._build_contacts(self.contacts)

    def _build_contacts(self, old, rows: slice | None = None):
        m = self.model
        return build_contacts(self.state.particle_x, m.particle_radius, self._particle_weight, self._link_keys,
                              m.params.young_de, m.params.stiffness_ratio, self._contact_skin_rel(), old, rows)

    def _contact_skin_rel(self):
        return self._skin_abs / float(self.model.particle_radius.min())

    def run(self, n_steps: int, callback=None, every: int = 1):
        """`n_steps` steps; ``callback(solver)`` every `every` steps (return True to stop early)."""
        with threads_for(self._work_items):
            for k in range(n_steps):
                self.step()
                if callback is not None and (k + 1) % every == 0 and callback(self):
                    break

    # --- diagnostics ---------------------------------------------------------------------------------
    def kinetic_energy(self, v=None, omega=None) -> float:
        """Translational + rotational kinetic energy [J] of the given (default: current half-step) velocities."""
        v = self.state.particle_v if v is None else v
        omega = self.state.particle_omega if omega is None else omega
        m = self.model
        return float(0.5 * np.sum(m.particle_mass * np.sum(v * v, axis=1))
                     + 0.5 * np.sum(m.particle_inertia * np.sum(omega * omega, axis=1)))

    def elastic_energy(self) -> float:
        """Recoverable elastic energy of intact links [J] (`femdem.dem.forces.link_elastic_energy`) at the
        configuration of the last `compute_forces` (the shear forces are updated there); call it between
        `compute_forces` and `advance`."""
        return links_elastic_energy(self.model, self.state)

    def link_damage(self) -> np.ndarray:
        """Per-link damage in [0, 1]: 1 when broken, else the tensile damage 1 - K_d/K_n."""
        m, s = self.model, self.state
        return link_damage(tensile_limit(m.link_fn_max, s.link_rate, m.params.rate_dependence), m.link_kn,
                           s.link_kappa, s.link_state, m.params.softening)

    def particle_damage(self) -> np.ndarray:
        """Share of each particle's links that are broken."""
        return particle_damage(self.model.link_pairs, self.state.link_state, self.model.n_particles)


def link_damage(fn_max, kn, kappa, link_state, softening: float) -> np.ndarray:
    """Per-link damage in [0, 1]: 1 when broken, else the tensile damage 1 - K_d/K_n of the Hentz envelope
    (`fn_max`: the links' current tensile limits, `femdem.dem.laws.rate.tensile_limit` with a rate-dependent law)."""
    from femdem.dem.laws.hentz import BROKEN

    u_el = fn_max / kn
    env = np.where(kappa <= u_el, kn * kappa,
                   np.clip(fn_max * (u_el * (1 + softening) - kappa) / (u_el * softening), 0.0, None))
    dmg = np.where(kappa > u_el, 1.0 - env / np.maximum(kn * kappa, 1e-300), 0.0)
    return np.where(link_state == BROKEN, 1.0, dmg)


def particle_damage(link_pairs, link_state, n_particles: int) -> np.ndarray:
    """Share of each particle's links that are broken."""
    broken = (link_state != 0).astype(np.float64)
    count = np.bincount(link_pairs.ravel(), minlength=n_particles).astype(np.float64)
    nb = np.bincount(link_pairs.ravel(), weights=np.repeat(broken, 2), minlength=n_particles)
    return np.divide(nb, count, out=np.zeros_like(nb), where=count > 0)
