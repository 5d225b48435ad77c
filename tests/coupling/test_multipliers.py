"""Multiplier variants: exact meets the constraints to round-off, Woodbury = direct factorisation (CSR and
element-structured G), the sparse Cholesky behind it, the fused residual / correction kernels against the CSR
operators, relaxed_diagonal = per-dof penalty, diagonal lumping, unknown names."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from femdem.coupling import CoupledSolver, couple
from femdem.coupling.kernels import constraint_residual, correct_fe_structured, correct_spheres, residual_structured
from femdem.coupling.multipliers import ConstraintSystem
from femdem.coupling.multipliers.cholesky import Cholesky, chol_solve, node_ordering
from femdem.coupling.multipliers.exact import Exact
from femdem.errors import InputError


@pytest.mark.parametrize("rotations", [True, False])
def test_exact_meets_the_constraints_every_step(compatible, block, rotations):
    br, fe, dem, _ = block
    model = couple(fe, dem, br, multiplier="exact", rotations=rotations)
    sol = CoupledSolver(model)
    compatible(sol, model, seed=3)
    scale = model.dt * 1.0                       # displacement per step at the velocity amplitude
    for _ in range(40):
        sol.step()
        gd, gw = sol.constraint_residual()
        assert gd < 1e-12 * scale * 1e3
        if rotations:
            assert gw < 1e-12 * scale / br.elem_size * 1e3
    # the constraints hold to round-off relative to the motion itself
    u = np.abs(sol.fe_state.node_u).max()
    assert sol.constraint_residual()[0] < 1e-10 * u


def test_woodbury_equals_the_direct_factorisation(compatible, block):
    br, fe, dem, _ = block
    model = couple(fe, dem, br, multiplier="exact")
    system = ConstraintSystem(model.G, model.fe_inv_mass, model.de_inv_mass, model.dt, 1.0,
                              n_translation=3 * model.n_coupled)
    g = np.random.default_rng(0).standard_normal(model.G.shape[0]) * 1e-9
    a = Exact(system).solve(g)
    b = Exact(system, direct=True).solve(g)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(b).max())
    # and it solves S lambda = g
    np.testing.assert_allclose(system.matrix() @ a, g, rtol=0, atol=1e-9 * np.abs(g).max())


def test_structured_woodbury_equals_the_direct_factorisation(compatible, block):
    """The solver's path: G applied per sphere (its element's N, grad N), one Numba call per solve."""
    br, fe, dem, _ = block
    model = couple(fe, dem, br, multiplier="exact")
    assert model.multiplier._ops is not None
    system = ConstraintSystem(model.G, model.fe_inv_mass, model.de_inv_mass, model.dt, 1.0,
                              n_translation=3 * model.n_coupled)
    direct = Exact(system, direct=True)
    rng = np.random.default_rng(1)
    for _ in range(2):                          # work arrays are reused: a second solve is as exact
        g = rng.standard_normal(model.G.shape[0]) * 1e-9
        a = model.multiplier.solve(g).copy()
        b = direct.solve(g)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(b).max())


def _random_spd(n, seed):
    """A sparse SPD matrix with a 3 x 3 block (node) structure, like Q."""
    rng = np.random.default_rng(seed)
    nn = n // 3
    E = sp.random(nn, nn, density=0.15, random_state=seed) + sp.eye(nn)
    pattern = sp.kron((E + E.T) != 0, np.ones((3, 3)), format="csr")
    B = pattern.multiply(rng.standard_normal(pattern.shape))
    A = (B @ B.T + sp.diags(rng.uniform(1.0, 2.0, n))).tocsc()
    return A, E


def test_cholesky_solves_spd_systems():
    A, E = _random_spd(60, seed=2)
    order_nodes = node_ordering(E)
    assert sorted(order_nodes) == list(range(E.shape[0]))
    order = (3 * order_nodes[:, None] + np.arange(3)).ravel()
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    ref = np.linalg.solve(A.toarray(), b)
    for ch in (Cholesky(A), Cholesky(A, order)):
        L = sp.csc_matrix((ch.lx, ch.li, ch.lp), shape=A.shape).toarray()
        assert np.allclose(np.triu(L, 1), 0.0)                         # lower triangular
        Ap = A.toarray()[np.ix_(ch.order, ch.order)]
        np.testing.assert_allclose(L @ L.T, Ap, rtol=0, atol=1e-12 * np.abs(Ap).max())
        np.testing.assert_allclose(ch.solve(b), ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
        # the supernodal solve and the column-by-column one agree
        x1, x2 = b[ch.order].copy(), b[ch.order].copy()
        ch.solve_permuted(x1)
        chol_solve(ch.lp, ch.li, ch.lx, ch.inv_diag, x2)
        np.testing.assert_allclose(x1, x2, rtol=1e-12, atol=1e-14 * np.abs(x2).max())
        assert ch.n_supernodes <= A.shape[0] // 3                       # a node's 3 dofs at least
    # the fill-reducing order does not fill more than the natural one here
    assert Cholesky(A, order).nnz <= Cholesky(A).nnz


def test_cholesky_rejects_an_indefinite_matrix():
    A = sp.csc_matrix(np.array([[1.0, 2.0], [2.0, 1.0]]))
    with pytest.raises(ValueError, match="not positive definite"):
        Cholesky(A)


def test_fused_kernels_equal_the_csr_operators(compatible, block):
    """residual_structured = [d - x0 - K u; theta - H u]; correct_fe_structured = G^T lambda and
    u += dt^2 M^-1 G^T lambda, also on a second call (it zeroes only the nodes it visits)."""
    br, fe, dem, _ = block
    model = couple(fe, dem, br, multiplier="exact")
    sol = CoupledSolver(model)
    compatible(sol, model, seed=7)
    for _ in range(3):
        sol.step()
    ops, ds, c = model.ops, sol.dem.state, model.coupled
    rng = np.random.default_rng(4)
    u = rng.standard_normal((model.fe.n_nodes, 3)) * 1e-6
    g1, g2 = np.empty(model.G.shape[0]), np.empty(model.G.shape[0])
    residual_structured(ops.nodes, ops.N, ops.dNdx, u, ds.particle_x, sol._x0c, ds.particle_theta, c, g1)
    constraint_residual(model.G.indptr, model.G.indices, model.G.data, u.reshape(-1), ds.particle_x, sol._x0c,
                        ds.particle_theta, c, g2)
    np.testing.assert_allclose(g1, g2, rtol=0, atol=1e-13 * np.abs(g2).max())
    f = np.zeros((model.fe.n_nodes, 3))
    inv_m = 1.0 / model.fe.node_mass
    dt2 = model.dt**2
    for _ in range(2):
        lam = rng.standard_normal(model.G.shape[0])
        u0 = u.copy()
        correct_fe_structured(ops.nodes, ops.N, ops.dNdx, lam, inv_m, dt2, u, f)
        ref = (model.GT @ lam).reshape(-1, 3)
        np.testing.assert_allclose(f, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        np.testing.assert_allclose(u - u0, dt2 * inv_m[:, None] * ref, rtol=0,
                                   atol=1e-10 * dt2 * np.abs(inv_m[:, None] * ref).max())
    # a mesh with more nodes than the spheres' element nodes: the kernel then visits only the overlap's nodes
    n_extra = ops.nodes.size + 1
    big_n = model.fe.n_nodes + n_extra
    u_big, f_big = np.zeros((big_n, 3)), np.zeros((big_n, 3))
    inv_big = np.concatenate([inv_m, np.ones(n_extra)])
    for _ in range(2):
        lam = rng.standard_normal(model.G.shape[0])
        u0 = u_big.copy()
        correct_fe_structured(ops.nodes, ops.N, ops.dNdx, lam, inv_big, dt2, u_big, f_big)
        ref = (model.GT @ lam).reshape(-1, 3)
        np.testing.assert_allclose(f_big[:model.fe.n_nodes], ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        assert not f_big[model.fe.n_nodes:].any() and not (u_big - u0)[model.fe.n_nodes:].any()
        np.testing.assert_allclose((u_big - u0)[:model.fe.n_nodes], dt2 * inv_m[:, None] * ref, rtol=0,
                                   atol=1e-10 * dt2 * np.abs(inv_m[:, None] * ref).max())


@pytest.mark.parametrize("variant", ["exact", "relaxed", "relaxed_linear"])
@pytest.mark.parametrize("rotations", [True, False])
def test_fused_exact_step_equals_the_four_kernels(compatible, block, rotations, variant):
    """Exact.step (residual + scatter, solve, gather + spheres, u_r += z) = the solver's steps (3)-(5); also
    for ``relaxed`` (lambda / r: u_r += z / r) and with a relaxation profile (G^T (lambda / r_j) scattered)."""
    br, fe, dem, _ = block
    kw = {"relaxation": 3.0, "relaxation_profile": "linear" if variant.endswith("_linear") else "uniform"}
    model = couple(fe, dem, br, multiplier=variant.split("_")[0], rotations=rotations,
                   **(kw if variant != "exact" else {}))
    m = model.multiplier
    assert m.fused
    sol = CoupledSolver(model)
    compatible(sol, model, seed=8)
    for _ in range(3):
        sol.step()
    ops, ds, c = model.ops, sol.dem.state, model.coupled
    rng = np.random.default_rng(9)
    u = rng.standard_normal((model.fe.n_nodes, 3)) * 1e-6
    arrays = [ds.particle_x + 1e-7 * rng.standard_normal(ds.particle_x.shape),
              ds.particle_theta + 1e-5 * rng.standard_normal(ds.particle_theta.shape),
              ds.particle_v.copy(), ds.particle_omega.copy()]
    v0c, w0c = ds.particle_v[c] * 0.9, ds.particle_omega[c] * 0.9
    x0c = sol._x0c
    # reference: the four kernels
    ua, (xa, ta, va, wa) = u.copy(), [a.copy() for a in arrays]
    ga, fa = np.empty(model.G.shape[0]), np.zeros((model.fe.n_nodes, 3))
    residual_structured(ops.nodes, ops.N, ops.dNdx, ua, xa, x0c, ta, c, ga)
    lam_a = m.solve(ga).copy()
    correct_fe_structured(ops.nodes, ops.N, ops.dNdx, lam_a, 1.0 / model.fe.node_mass, model.dt**2, ua, fa)
    work_a = correct_spheres(c, model.de_inv_mass, lam_a, model.dt, xa, va, ta, wa, v0c, w0c)
    # fused
    ub, (xb, tb, vb, wb) = u.copy(), [a.copy() for a in arrays]
    gb, fb = np.empty(model.G.shape[0]), np.zeros((model.fe.n_nodes, 3))
    lam_b, work_b = m.step(ub, xb, tb, vb, wb, c, x0c, v0c, w0c, gb, fb)
    np.testing.assert_allclose(gb, ga, rtol=0, atol=1e-13 * np.abs(ga).max())
    np.testing.assert_allclose(lam_b, lam_a, rtol=0, atol=1e-9 * np.abs(lam_a).max())
    np.testing.assert_allclose(fb, fa, rtol=0, atol=1e-9 * np.abs(fa).max())
    for a, b in ((ua, ub), (xa, xb), (ta, tb), (va, vb), (wa, wb)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())
    assert work_b == pytest.approx(work_a, rel=1e-9, abs=1e-12 * abs(work_a))
    # and the corrected state meets the constraints, d - x0 = K u, theta = H u; relaxed: 1 - 1/r of the residual
    # is left (d and u both move by 1/r of the exact correction); a profile has no closed form for what is left
    if variant != "relaxed_linear":
        left = 1.0 - 1.0 / model.relaxation if variant == "relaxed" else 0.0
        nt = 3 * model.n_coupled
        gd = (xb[c] - x0c).reshape(-1) - model.K @ ub.reshape(-1)
        assert np.abs(gd - left * ga[:nt]).max() < 1e-10 * np.abs(ga).max()
        if rotations:
            gw = tb[c].reshape(-1) - model.H @ ub.reshape(-1)
            assert np.abs(gw - left * ga[nt:]).max() < 1e-10 * np.abs(ga[nt:]).max()


def test_fused_step_prefetches_the_factor(block):
    """Pass 1 asks for the Cholesky factor ahead of the solve (x86-64: prefetcht0 in the compiled step)."""
    import platform

    from femdem.coupling.multipliers.exact import _exact_step

    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("the instruction checked is x86-64's")
    from numba import njit

    from femdem.coupling.kernels import CONTRACT

    br, fe, dem, _ = block
    sol = CoupledSolver(couple(fe, dem, br, multiplier="exact"))
    sol.step()
    sig = _exact_step.signatures[0]
    fresh = njit(fastmath=CONTRACT)(_exact_step.py_func)        # the cached kernel cannot show its assembly
    fresh.compile(sig)
    assert "prefetcht0" in fresh.inspect_asm(sig).lower()


def test_fused_step_in_the_solver_follows_the_four_kernel_trajectory(compatible, block):
    """The solver runs `Exact.step` (steps (3)-(5) in two passes); with the same multipliers behind an object
    that offers `solve` only, it runs its four separate kernels. Both give the same trajectory, multiplier work
    and constraint residual to round-off."""
    import dataclasses

    br, fe, dem, _ = block

    class SolveOnly:
        calls = 0

        def __init__(self, inner):
            self.name, self.inner = inner.name, inner

        def solve(self, g):
            SolveOnly.calls += 1
            return self.inner.solve(g)

    runs = []
    for fused in (True, False):
        model = couple(fe, dem, br, multiplier="exact")
        assert model.multiplier.fused
        if fused:
            exact, steps = model.multiplier, []
            real_step = exact.step
            exact.step = lambda *a: steps.append(1) or real_step(*a)     # count the solver's calls
        else:
            model = dataclasses.replace(model, multiplier=SolveOnly(model.multiplier))
        sol = CoupledSolver(model)
        compatible(sol, model, seed=11)
        for _ in range(60):
            sol.step()
        runs.append((sol.fe_state.node_u.copy(), sol.dem.state.particle_x.copy(), sol.dem.state.particle_theta.copy(),
                     sol.work_de, sol.work_fe, sol.constraint_residual()))
    (ua, xa, ta, wda, wfa, ra), (ub, xb, tb, wdb, wfb, rb) = runs
    assert len(steps) == 60 and SolveOnly.calls == 60     # run 1 took the fused step, run 2 the four kernels
    for a, b in ((ua, ub), (xa, xb), (ta, tb)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-10 * np.abs(a).max())
    scale = abs(wda) + abs(wfa) + 1e-30
    assert abs(wdb - wda) < 1e-6 * scale + 1e-20 and abs(wfb - wfa) < 1e-6 * scale + 1e-20
    assert ra[0] < 1e-10 * np.abs(ua).max() and rb[0] < 1e-10 * np.abs(ub).max()


@pytest.mark.parametrize("profile", ["uniform", "linear"])
def test_relaxed_diagonal_equals_per_dof_penalty(compatible, block, profile):
    br, fe, dem, _ = block
    runs = []
    for name in ("relaxed_diagonal", "penalty"):
        model = couple(fe, dem, br, multiplier=name, relaxation_profile=profile)
        sol = CoupledSolver(model)
        compatible(sol, model, seed=5)
        for _ in range(100):
            sol.step()
        runs.append((sol.fe_state.node_u.copy(), sol.dem.state.particle_x.copy(), sol.dem.state.particle_theta.copy()))
    for a, b in zip(*runs):
        # different floating-point paths (g / (r rowsum) vs kappa g), amplified over 100 steps
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max())


def test_penalty_coefficients(compatible, block):
    br, fe, dem, _ = block
    per = couple(fe, dem, br, multiplier="penalty").multiplier.kappa
    const = couple(fe, dem, br, multiplier="penalty_min").multiplier.kappa
    nt = 3 * br.n_coupled
    assert (per > 0).all()
    np.testing.assert_allclose(const[:nt], per[:nt].min(), rtol=0)
    np.testing.assert_allclose(const[nt:], per[nt:].min(), rtol=0)


def test_block_lumped_diagonals_are_positive_here(compatible, block):
    br, fe, dem, _ = block
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        diagonal = couple(fe, dem, br, multiplier="diagonal").multiplier
    assert not [w for w in caught if "row sums are not positive" in str(w.message)]      # no fallback here
    assert np.all(diagonal._inv > 0.0) and np.all(np.isfinite(diagonal._inv))


def test_relaxation_defaults_to_de_layers(compatible, block):
    br, fe, dem, _ = block
    model = couple(fe, dem, br, multiplier="relaxed")
    assert model.relaxation == pytest.approx(br.de_layers)
    lam_e = couple(fe, dem, br, multiplier="exact").multiplier
    g = np.ones(model.G.shape[0]) * 1e-9
    np.testing.assert_allclose(model.multiplier.solve(g), lam_e.solve(g) / br.de_layers, rtol=1e-12)


def test_relaxation_profiles():
    from femdem.coupling.solver import relaxation_per_sphere

    alpha = np.linspace(0.0, 1.0, 1001)
    np.testing.assert_array_equal(relaxation_per_sphere(12.0, alpha), 12.0)
    r = relaxation_per_sphere(12.0, alpha, "linear")
    assert r[0] == 23.0 and r[-1] == 1.0 and np.all(np.diff(r) < 0)      # 2 r - 1 at the DE edge, 1 at the FE edge
    assert r.mean() == pytest.approx(12.0, rel=1e-12)                    # the same mean as uniform r
    np.testing.assert_array_equal(relaxation_per_sphere(1.0, alpha, "linear"), 1.0)   # r = 1: no relaxation
    with pytest.raises(InputError, match="coupling.relaxation_profile = 'cubic': must be one of uniform, linear"):
        relaxation_per_sphere(12.0, alpha, "cubic")


@pytest.mark.parametrize("rotations", [True, False])
def test_linear_profile_divides_each_row_by_its_spheres_r(compatible, block, rotations):
    br, fe, dem, _ = block
    uniform = couple(fe, dem, br, multiplier="relaxed", rotations=rotations)
    linear = couple(fe, dem, br, multiplier="relaxed", rotations=rotations, relaxation_profile="linear")
    assert linear.relaxation == uniform.relaxation == pytest.approx(br.de_layers)
    assert linear.relaxation_profile == "linear" and uniform.relaxation_profile == "uniform"
    r_c = 1.0 + 2.0 * (br.de_layers - 1.0) * (1.0 - br.particle_alpha[br.coupled])   # the documented formula
    assert r_c.min() >= 1.0 and r_c.min() < r_c.max() <= 2.0 * br.de_layers - 1.0
    g = np.random.default_rng(4).standard_normal(uniform.G.shape[0]) * 1e-9
    lam_u = uniform.multiplier.solve(g).copy()
    lam_l = linear.multiplier.solve(g)
    # both divide the same exact multipliers: by r, or by the r of the row's sphere (translations, rotations)
    rows = np.tile(np.repeat(r_c, 3), 2 if rotations else 1)
    np.testing.assert_allclose(lam_l * rows, lam_u * uniform.relaxation, rtol=1e-12,
                               atol=1e-12 * np.abs(lam_u).max() * uniform.relaxation)


def test_unknown_multiplier(compatible, block):
    br, fe, dem, _ = block
    with pytest.raises(InputError, match="coupling.multiplier = 'lagrange'"):
        couple(fe, dem, br, multiplier="lagrange")
