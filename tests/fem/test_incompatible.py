"""Hex8 with incompatible modes (femdem.fem.incompatible): exact pure bending, the patch test on distorted
elements, rigid motions, and the case option."""

import numpy as np
import pytest

from femdem import fem
from femdem.fem.model import stiffness_matrix
from femdem.studies.bending import FULL, fe_flexural_modulus, parse_options

STEEL_LIKE = fem.LinearElastic(34e9, 0.2, 2400.0)


def test_pure_bending_is_exact_with_four_elements_through_the_depth():
    """Four-point bending of a 0.8 x 0.08 x 0.08 m strip: between the loads M = E I kappa exactly (Saint-Venant);
    the condensed element gives E at T/4, plain hex8 locks (3 % too stiff)."""
    opts = parse_options({}, False)
    e_inc, _ = fe_flexural_modulus(opts, 4, incompatible=True)
    e_plain, _ = fe_flexural_modulus(opts, 4)
    assert abs(e_inc / FULL["young"] - 1) < 1e-5
    assert e_plain / FULL["young"] > 1.02


def _distorted_mesh(seed=0):
    mesh = fem.box_mesh([0, 0, 0], [0.03, 0.03, 0.03], 0.01)
    x = mesh.node_x.copy()
    inner = np.all((x > 1e-9) & (x < 0.03 - 1e-9), axis=1)
    x[inner] += np.random.default_rng(seed).uniform(-2e-3, 2e-3, (inner.sum(), 3))
    return fem.Mesh(x, mesh.elem_nodes, mesh.elem_type), inner


def test_patch_test_on_distorted_elements():
    """A linear displacement field on a mesh of distorted elements: no force on the interior nodes and the strain
    energy of the continuum, 1/2 V eps : C : eps (Taylor's correction of the modes' gradients)."""
    mesh, inner = _distorted_mesh()
    A = np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.2, 0.6, 0.8]]) * 1e-4
    u = mesh.node_x @ A.T
    K = stiffness_matrix(fem.build_model(mesh, STEEL_LIKE, incompatible_modes=True, share=False)).tocsr()
    f = (K @ u.ravel()).reshape(-1, 3)
    scale = np.abs(f).max()
    assert np.abs(f[inner]).max() < 1e-9 * scale
    eps = 0.5 * (A + A.T)
    lam, mu = STEEL_LIKE.lame_lambda, STEEL_LIKE.shear_modulus
    energy = 0.5 * 0.03**3 * (lam * np.trace(eps) ** 2 + 2 * mu * np.sum(eps * eps))
    assert 0.5 * u.ravel() @ (K @ u.ravel()) == pytest.approx(energy, rel=1e-10)


def test_rigid_motions_carry_no_force_and_the_option_off_is_todays_element():
    mesh, _ = _distorted_mesh(1)
    K = stiffness_matrix(fem.build_model(mesh, STEEL_LIKE, incompatible_modes=True)).tocsr()
    w = np.array([0.3, -0.2, 0.5])
    u = np.cross(w, mesh.node_x - 0.015) + np.array([1e-3, 2e-3, -1e-3])
    f = K @ u.ravel()
    assert np.abs(f).max() < 1e-12 * np.abs(K).max() * np.abs(u).max() * 100
    plain = fem.build_model(mesh, STEEL_LIKE)
    again = fem.build_model(mesh, STEEL_LIKE, incompatible_modes=False)
    np.testing.assert_array_equal(stiffness_matrix(plain).toarray(), stiffness_matrix(again).toarray())
    # softer than the plain element in bending, never stiffer: the condensation removes energy
    Kp = stiffness_matrix(plain).tocsr()
    rng = np.random.default_rng(2)
    for _ in range(5):
        v = rng.normal(size=K.shape[0])
        assert v @ (K @ v) <= v @ (Kp @ v) * (1 + 1e-12)


def test_only_for_hex8(tmp_path, capsys):
    from femdem.cli import main

    case = tmp_path / "case.toml"
    case.write_text('[fem]\nbox = { lo = [0, 0, 0], hi = [0.1, 0.02, 0.02], elem_size = 0.01 }\nelement = "tet4"\n'
                    'incompatible_modes = true\n[run]\nduration = 1e-6\n')
    rc = main(["run", str(case), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "incompatible_modes" in err and len(err.strip().splitlines()) == 1
