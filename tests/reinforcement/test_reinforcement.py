"""Reinforcement (femdem.reinforcement): the steel law, the bond law, embedding in FE elements, conservation and the
stable step, each against a closed form or a conservation law."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from femdem.dem.packing import pack_region
from femdem.dem.regions import Box
from femdem.errors import InputError
from femdem.reinforcement import Bar, BondParams, Reinforcement, SphereHost, SteelParams, layer_bars, spheres_in_bars
from femdem.reinforcement.steel import segment_forces
from femdem.studies.uniaxial import DEFAULT_PARAMS as P

STEEL = SteelParams()


def _host(x, r, density=2400.0):
    m = density * 4.0 / 3.0 * math.pi * r**3
    return SphereHost(x, r, m, np.ones(len(x), bool), P.young_de, P.tensile_strength, P.softening, P.gamma,
                      P.contact_friction_angle)


@pytest.fixture(scope="module")
def block():
    """A 40 x 16 x 16 mm packing of 1 mm spheres with an 8 mm bar along its axis (spheres inside it removed)."""
    pk = pack_region(Box((0.0, 0.0, 0.0), (0.04, 0.016, 0.016)), 1e-3, 0.25, seed=3)
    bar = Bar((0.0, 0.008, 0.008), (0.04, 0.008, 0.008), 0.008)
    keep = ~spheres_in_bars([bar], pk.particle_x)
    return pk.particle_x[keep].copy(), pk.particle_radius[keep].copy(), bar


def _pull(rebar, n_steps, dt, velocity, sphere_x=None, sphere_f=None):
    """Hold node 0 (or nothing, with spheres), drive the last node along x at `velocity`; the axial force history."""
    rebar.fixed[-1, 0], rebar.v_fixed[-1, 0] = True, velocity
    out = []
    for _ in range(n_steps):
        if sphere_f is not None:
            sphere_f[:] = 0.0
        rebar.forces(sphere_x, sphere_f)
        rebar.advance(dt)
        out.append(rebar.axial_force().copy())
    return np.array(out)


def test_steel_tension_follows_the_bilinear_law():
    """A bar pulled slowly: axial force = (f_y + E_t (eps - eps_y)) A past yield, E_t = E H / (E + H) (1D plasticity
    with linear isotropic hardening); unloading is elastic (slope E); past eps_u the segments break."""
    bar = Bar((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), 0.008)
    rb = Reinforcement([bar], STEEL, BondParams(), compressive_strength=38e6, unbonded=True)
    dt = 0.5 * 2.0 / math.sqrt(rb.stiffness_bound(None, None))
    rb.fixed[0, :] = True
    eps_target = 0.02
    n = int(eps_target * bar.length / 0.5 / dt)
    force = _pull(rb, n, dt, 0.5)
    eps = (rb.node_x[-1, 0] - rb.node_x[0, 0]) / bar.length - 1.0
    E, H, fy = STEEL.young, STEEL.hardening, STEEL.yield_strength
    expected = (fy + E * H / (E + H) * (eps - fy / E)) * bar.area
    assert_allclose(force[-1].mean(), expected, rtol=2e-3)
    # plastic work ~ A L (f_y q + H q^2 / 2) with q the plastic strain
    q = rb.seg_q.mean()
    assert_allclose(rb.plastic_work, bar.area * bar.length * (fy * q + 0.5 * H * q * q), rtol=0.03)


def test_steel_unloads_elastically_and_yields_again_in_compression():
    """Strain imposed in small increments (static): loading to 2 %, the stress is f_y + E_t (eps - eps_y);
    unloading by 0.1 % lowers it by E 0.001 with no new plastic strain; reversed loading yields at -(f_y + H q)."""
    rb = Reinforcement([Bar((0, 0, 0), (0.01, 0, 0), 0.004)], STEEL, BondParams(), compressive_strength=38e6,
                       unbonded=True)
    E, H, fy = STEEL.young, STEEL.hardening, STEEL.yield_strength

    def strain_to(eps):
        rb.node_x[:, 0] = rb.node_x0[:, 0] * (1.0 + eps)
        rb.forces()
        return rb.seg_stress[0]

    for eps in np.linspace(0.0, 0.02, 401):
        sigma = strain_to(eps)
    assert_allclose(sigma, fy + E * H / (E + H) * (0.02 - fy / E), rtol=1e-12)
    q = rb.seg_q[0]
    assert_allclose(strain_to(0.019), sigma - E * 0.001, rtol=1e-12)
    assert rb.seg_q[0] == q
    for eps in np.linspace(0.019, 0.0, 381):
        sigma = strain_to(eps)
    assert_allclose(sigma, -(fy + H * rb.seg_q[0]), rtol=1e-12)     # yielding in compression, hardened
    assert rb.seg_q[0] > q


def test_steel_ruptures_at_the_rupture_strain():
    rb = Reinforcement([Bar((0, 0, 0), (0.02, 0, 0), 0.004)], STEEL, BondParams(), compressive_strength=38e6,
                       unbonded=True)
    rb.node_x[:, 0] *= 1.0 + 0.99 * STEEL.rupture_strain
    rb.forces()
    assert not rb.seg_state.any() and (rb.seg_stress > STEEL.yield_strength).all()
    rb.node_x[:, 0] = rb.node_x0[:, 0] * (1.0 + 1.01 * STEEL.rupture_strain)
    rb.forces()
    assert rb.seg_state.all() and not rb.seg_stress.any() and not rb.node_f.any()


def test_segment_kernel_is_objective_and_balanced():
    """A rigid rotation strains nothing; the two end forces are equal and opposite along the segment."""
    rng = np.random.default_rng(1)
    x0 = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    seg = np.array([[0, 1]])
    args = (np.array([0.01]), np.array([1e-4]), STEEL.young, STEEL.yield_strength, STEEL.hardening,
            STEEL.rupture_strain)
    f = np.zeros((2, 3))
    state = (np.zeros(1, np.int8), np.zeros(1), np.zeros(1), np.zeros(1))
    segment_forces(seg, *args, x0 @ q.T + 0.3, *state, f)
    assert np.abs(f).max() < 1e-6                                   # round-off of a 0.01 m length
    x = x0 * [1.001, 1, 1]
    segment_forces(seg, *args, x @ q.T, *state, f)
    assert_allclose(f[0] + f[1], 0.0, atol=1e-9)
    assert_allclose(f[0] @ q[:, 0], STEEL.young * 1e-4 * 0.001, rtol=1e-9)   # tension pulls a towards b


def test_pull_out_capacity_is_bond_strength_times_bar_surface(block):
    """Closed form: a bar pulled out of concrete held in place resists tau_max pi d L (the bond areas share the
    bar's surface), and the bond dissipates that force times the slip."""
    x, r, bar = block
    rb = Reinforcement([bar], STEEL, BondParams(), compressive_strength=38e6, spheres=_host(x, r))
    m = _host(x, r).mass
    dt = 0.5 * 2.0 / math.sqrt(rb.stiffness_bound(m, None))
    f = np.zeros_like(x)
    v = 0.2
    n = int(1.5e-3 / v / dt)                            # 1.5 mm: past s_1 = 0.6 mm
    _pull(rb, n, dt, v, x, f)
    capacity = rb.tau_max * math.pi * bar.diameter * bar.length
    assert_allclose(rb.tau_max, 2.0e6 * math.sqrt(38.0))        # Model Code 2010 default from f_c = 38 MPa
    assert_allclose(f[:, 0].sum(), capacity, rtol=1e-9)         # every bond slips: the spheres get the capacity
    assert_allclose(rb.bond_cap.sum(), capacity, rtol=1e-12)
    assert len(rb.bond_sphere) > 300 and not rb.bond_state.any()
    assert rb.slip_work > 0.0


def test_embedded_bar_follows_a_linear_field_exactly():
    """In hex8 elements an affine field u = A X is interpolated exactly, so an embedded bar along e has strain
    e . A e and carries E A_s (e . A e); its nodal forces on the mesh sum to zero."""
    from femdem.fem import box_mesh

    mesh = box_mesh((0.0, 0.0, 0.0), (0.1, 0.05, 0.05), 0.01)
    e = np.array([0.9, 0.3, 0.2]) / np.linalg.norm([0.9, 0.3, 0.2])
    start = np.array([0.01, 0.01, 0.01])
    bar = Bar(tuple(start), tuple(start + 0.08 * e), 0.006)
    rb = Reinforcement([bar], STEEL, BondParams(), compressive_strength=38e6, mesh=mesh)
    assert rb.embedded.all()
    A = 1e-4 * np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.2, 0.0, 0.8]])
    u = mesh.node_x @ A.T
    f = np.zeros_like(u)
    rb.forces(fe_u=u, fe_f=f)
    strain = e @ A @ e
    assert_allclose(rb.seg_stress, STEEL.young * strain, rtol=2e-4)     # small strain: the length's, not e.A e
    assert_allclose(f.sum(axis=0), 0.0, atol=1e-9 * np.abs(f).max())
    assert_allclose(rb.fe_mass(mesh.n_nodes).sum(), STEEL.density * bar.area * bar.length, rtol=1e-12)


def test_free_bar_and_spheres_conserve_momentum_and_energy(block):
    """No external force: the momentum of spheres + bar nodes is constant to round-off; with elastic bonds and
    steel (small motions) the total energy of links, bonds, steel and motion is constant (central differences)."""
    from femdem.dem.model import build_model
    from femdem.dem.simulation import DEMSolver

    x, r, bar = block
    model = build_model(x, r, P, density=2400.0)
    host = SphereHost(model.particle_x0, r, model.particle_mass, np.ones(len(x), bool), P.young_de,
                      P.tensile_strength, P.softening, P.gamma,
                      P.contact_friction_angle)
    rb = Reinforcement([bar], STEEL, BondParams(), compressive_strength=38e6, spheres=host)
    sv = DEMSolver(model, contacts=False)
    dt = 0.8 * 2.0 / math.sqrt((2.0 / sv.dt_critical) ** 2 + rb.stiffness_bound(model.particle_mass, None))
    sv.dt = dt
    rng = np.random.default_rng(4)
    rb.node_v[:] = rng.normal(0.0, 1e-3, rb.node_v.shape)      # a small kick to the bar only

    def momentum():
        return (model.particle_mass[:, None] * sv.state.particle_v).sum(axis=0) + \
            (rb.node_mass[:, None] * rb.node_v).sum(axis=0)

    def energy(v_before, w_before, rb_v_before):
        e = 0.5 * np.sum(model.particle_mass * np.sum(v_before * sv.state.particle_v, axis=1))
        e += 0.5 * np.sum(model.particle_inertia * np.sum(w_before * sv.state.particle_omega, axis=1))
        e += 0.5 * np.sum(rb.node_mass * np.sum(rb_v_before * rb.node_v, axis=1))
        return e

    p0 = momentum()
    scale = float((rb.node_mass[:, None] * np.abs(rb.node_v)).sum())
    energies = []
    for k in range(3000):
        sv.compute_forces()
        rb.forces(sv.state.particle_x, sv.force)
        elastic = sv.elastic_energy() + rb.steel_energy() + rb.bond_energy(sv.state.particle_x)
        v0, w0, b0 = sv.state.particle_v.copy(), sv.state.particle_omega.copy(), rb.node_v.copy()
        sv.advance()
        rb.advance(dt)
        energies.append(energy(v0, w0, b0) + elastic)
    assert_allclose(momentum(), p0, atol=1e-12 * scale)
    assert not rb.bond_state.any() and not rb.seg_q.any() and not np.any(rb.bond_slip)
    energies = np.array(energies)
    assert np.abs(energies - energies[0]).max() <= 1e-5 * energies[0]        # 5.1e-7 measured


def test_stable_step_bound_holds(block):
    """The rebar's Gershgorin bound is at least the largest eigenvalue of M^-1 K_r (K_r assembled by finite
    differences of the forces on a small system), so the step it gives is stable."""
    import scipy.linalg as sl

    x, r, bar = block
    sel = np.flatnonzero(np.abs(x[:, 0] - 0.02) < 0.004)           # a slice: a few hundred dofs
    bar = Bar((0.017, 0.008, 0.008), (0.023, 0.008, 0.008), 0.008)
    host = _host(x[sel], r[sel])
    rb = Reinforcement([bar], STEEL, BondParams(), compressive_strength=38e6,
                       spheres=host, segment=0.002)
    nb, ns = len(rb.node_x0), len(sel)
    h = 1e-10
    n_dof = 3 * (ns + nb)
    K = np.zeros((n_dof, n_dof))
    base_x = host.x0.copy()
    for d in range(n_dof):
        xs, xb = base_x.copy(), rb.node_x0.copy()
        if d < 3 * ns:
            xs[d // 3, d % 3] += h
        else:
            xb[(d - 3 * ns) // 3, d % 3] += h
        rb.node_x[:] = xb
        f = np.zeros_like(xs)
        rb.forces(xs, f)
        K[:, d] = -np.concatenate([f.ravel(), rb.node_f.ravel()]) / h
    rb.bond_kappa[:] = 0.0
    m = np.repeat(np.concatenate([host.mass, rb.node_mass]), 3)
    lam = sl.eigvalsh(0.5 * (K + K.T) / np.sqrt(np.outer(m, m))).max()
    bound = rb.stiffness_bound(host.mass, None)
    assert lam <= bound * (1 + 1e-6)
    assert bound <= 4.0 * lam                                        # and not far above it (1.7 x here)


def test_layers_and_bad_bars():
    bars = layer_bars((0, 0, 0), (1.0, 0.5, 0.2), direction="x", normal="z", value=0.03, spacing=0.1, diameter=0.01,
                      cover=0.03)
    assert len(bars) == 5 and all(b.start[0] == 0.03 and b.end[0] == 0.97 and b.start[2] == 0.03 for b in bars)
    assert_allclose([b.start[1] for b in bars], [0.05, 0.15, 0.25, 0.35, 0.45])
    with pytest.raises(InputError, match="outside the body"):
        layer_bars((0, 0, 0), (1, 1, 1), direction="x", normal="z", value=1.5, spacing=0.1, diameter=0.01, cover=0)
    with pytest.raises(InputError, match="diameter"):
        Bar((0, 0, 0), (1, 0, 0), -0.01)
    with pytest.raises(InputError, match="rupture_strain"):
        SteelParams(rupture_strain=0.001)
    with pytest.raises(InputError, match="leaves the body"):
        Reinforcement([Bar((0, 0, 0), (1, 0, 0), 0.01)], STEEL, BondParams(), compressive_strength=38e6)


def test_bond_opening_gap_and_broken_bond():
    """One bond of a sphere 2.5 mm from a bar's axis. Opening: elastic k_n u_r to f_t A_k, then (past (1 + zeta)
    times that) a gap carrying no tension, the slip capacity reduced to (1 - u_r / h_r) tau_max A_k; at u_r = h_r
    (the rib height) the bond is broken: open it carries nothing, pressed towards the bar it bears k_n u_r, and
    its slip force is capped at tan(phi_c) |F_r| (Coulomb)."""
    x = np.array([[0.005, 0.0, 0.0025]])
    r = np.array([1e-3])
    rb = Reinforcement([Bar((0.0, 0.0, 0.0), (0.01, 0.0, 0.0), 0.002)], STEEL, BondParams(),
                       compressive_strength=38e6, spheres=_host(x, r), segment=0.01, unbonded=True)
    assert len(rb.bond_sphere) == 1
    kn, ft, gap, cap = rb.bond_kn[0], rb.bond_ft[0], rb.bond_gap[0], rb.bond_cap[0]
    assert_allclose(gap, 0.07 * 0.002)
    f = np.zeros_like(x)

    def at(dz, dx=0.0):
        f[:] = 0.0
        rb.forces(x + [[dx, 0.0, dz]], f)
        return f[0].copy()

    assert_allclose(at(0.5 * ft / kn), [0.0, 0.0, -0.5 * ft], rtol=1e-9)         # elastic opening
    u = 0.3 * gap                                                                 # far past f_t: a gap
    fz = at(u)
    assert rb.bond_state[0] == 0 and abs(fz[2]) < 1e-9 * ft
    fx = at(u, dx=0.01)[0]                                                        # slides: reduced capacity
    assert_allclose(-fx, 0.7 * cap, rtol=1e-9)
    at(1.01 * gap)
    assert rb.bond_state[0] == 1
    assert not at(0.5 * ft / kn).any()                                            # open: nothing
    fz = at(-1e-6)[2]
    assert_allclose(fz, kn * 1e-6, rtol=1e-9)                                     # pushed back by the bar
    fx = at(-1e-6, dx=0.011)[0]                                                   # slides along the bar
    assert_allclose(-fx, math.tan(P.contact_friction_angle) * kn * 1e-6, rtol=1e-9)
