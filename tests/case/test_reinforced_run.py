"""femdem run with `[reinforcement]`: a reinforced coupled slab and a reinforced DEM specimen -- outputs, bitwise
restart, bad input."""

import json

import meshio
import numpy as np
import pytest
from case_texts import COUPLED_CASE, DEM_CASE, FE_CASE
from run_helpers import bad_run, restart_halfway
from test_run import pvd_files

from femdem.cli import main
from femdem.io.checkpoint import read_checkpoint
from femdem.io.history import read_history

LAYER = """
[reinforcement]
[[reinforcement.layers]]
direction = "x"
normal = "z"
value = 0.005
spacing = 0.02
diameter = 0.004
cover = 0.002
"""
RC_CASE = COUPLED_CASE.replace("[output]", LAYER + "\n[output]")
DEM_RC_CASE = DEM_CASE.replace("[output]", """
[[reinforcement.bars]]
start = [0.006, 0.006, 0.001]
end = [0.006, 0.006, 0.023]
diameter = 0.003
name = "axis"

[output]""")


FE_RC_CASE = FE_CASE.replace("[output]", """
[[reinforcement.bars]]
start = [0.0, 0.01, 0.01]
end = [0.2, 0.01, 0.01]
diameter = 0.006

[output]""")


@pytest.fixture(scope="module")
def rc_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rc")
    case = folder / "case.toml"
    case.write_text(RC_CASE)
    out = folder / "out"
    assert main(["run", str(case), "--out", str(out), "--quiet"]) == 0
    return case, out


def test_reinforced_slab_outputs(rc_run):
    """Three bars along x, 2 mm cover: embedded in the FE slab and the overlap, bonded to the spheres of the core;
    their frames, history columns and summary."""
    _, out = rc_run
    s = json.loads((out / "summary.json").read_text())["coupled"]
    rb = s["reinforcement"]
    assert rb["bars"] == 3 and 0 < rb["embedded_nodes"] < rb["nodes"] and rb["bonds"] > 0
    assert rb["max_stress"] > 0.0
    assert abs(rb["steel_mass"] - 3 * 7850.0 * np.pi * 0.002**2 * 0.096) < 1e-9
    h = read_history(out / "history.csv")
    for col in ("rebar_elastic_energy", "rebar_kinetic_energy", "bond_elastic_energy", "rebar_plastic_work",
                "bond_slip_work", "rebar_max_stress", "rebar_broken_segments", "bond_broken"):
        assert col in h, col
    assert h["rebar_elastic_energy"].max() > 0.0
    frames = pvd_files(out / "rebar.pvd")
    assert len(frames) == len(pvd_files(out / "fe.pvd"))
    bars = meshio.read(out / frames[-1][1])
    assert bars.cells[0].type == "line" and len(bars.cells[0].data) == rb["segments"]
    assert {"stress", "axial_force", "plastic_strain", "broken", "bar"} <= set(bars.cell_data)
    assert set(np.unique(bars.cell_data["bar"][0])) == {0.0, 1.0, 2.0}
    assert {"displacement", "embedded"} <= set(bars.point_data)
    assert np.abs(bars.point_data["displacement"]).max() > 0.0
    assert "reinforcement: 3 bars" in (out / "run.log").read_text()


def test_reinforcement_removes_the_spheres_inside_the_bars(rc_run, tmp_path):
    _, out = rc_run
    plain = tmp_path / "plain"
    (tmp_path / "case.toml").write_text(COUPLED_CASE)
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(plain), "--quiet",
                 "--set", "run.duration=1e-6"]) == 0
    n_rc = json.loads((out / "summary.json").read_text())["coupled"]["dem"]["n_particles"]
    n_plain = json.loads((plain / "summary.json").read_text())["coupled"]["dem"]["n_particles"]
    assert 0 < n_plain - n_rc < 0.1 * n_plain


def test_reinforced_restart_is_bitwise(rc_run, tmp_path):
    """N steps ≡ N/2 steps + --restart for N/2, the bars' state (positions, stresses, bond slips) included."""
    case, out = rc_run
    mid, _ = restart_halfway(case, out, tmp_path, 6e-5 / 3)
    assert any(k.startswith("rebar/") for k in mid)


def test_reinforced_dem_run_and_restart(tmp_path):
    """A bar along a DEM specimen under compression: bonded, loaded, bitwise on restart."""
    case = tmp_path / "case.toml"
    case.write_text(DEM_RC_CASE)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--quiet"]) == 0
    rb = json.loads((out / "summary.json").read_text())["dem"]["reinforcement"]
    assert rb["embedded_nodes"] == 0 and rb["bonds"] > 0 and rb["max_stress"] > 0
    restart_halfway(case, out, tmp_path, 3e-5)


def _bad(tmp_path, capsys, text):
    return bad_run(tmp_path, capsys, text)


@pytest.mark.parametrize("old, new, message", [
    ("value = 0.005", "value = 0.05", "reinforcement.layers.0: value = 0.05 m lies outside the body"),
    ("cover = 0.002", "cover = 0.05", "reinforcement.layers.0: cover = 0.05 m leaves no room"),
    ('normal = "z"', 'normal = "x"', "reinforcement.layers.0: direction and normal are both x"),
    ("diameter = 0.004", "diameter = -0.004", "reinforcement.layers.0.diameter = -0.004: must be > 0"),
    ("[reinforcement]\n", '[reinforcement]\nsteel = { rupture_strain = 0.001 }\n',
     "reinforcement.steel.rupture_strain = 0.001: must exceed the yield strain"),
    ("[reinforcement]\n", '[reinforcement]\nbond = { slips = 1e-3 }\n', "reinforcement.bond.slips"),
    ("[[reinforcement.layers]]\ndirection", "[[reinforcement.bars]]\nstart = [0.05, 0.03, 0.005]\n"
     "end = [0.3, 0.03, 0.005]\ndiameter = 0.004\n[[reinforcement.layers]]\ndirection",
     "reinforcement.bars.0 leaves the body near"),
    ("spacing = 0.02", "spacing = 0.003", "reinforcement.layers.0: spacing = 0.003 m is less than the diameter"),
])
def test_bad_reinforcement(tmp_path, capsys, old, new, message):
    assert old in RC_CASE
    err = _bad(tmp_path, capsys, RC_CASE.replace(old, new, 1))
    assert message in err, err


def test_reinforcement_without_bars(tmp_path, capsys):
    err = _bad(tmp_path, capsys, COUPLED_CASE.replace("[output]", "[reinforcement]\nsegment = 0.01\n[output]"))
    assert "reinforcement.bars: is missing" in err, err


def test_reinforced_coupled_model_conserves_momentum(tmp_path):
    """No impactor, no supports, the spheres set moving and the mesh at rest: the multipliers, the embedded and
    the bonded bars exchange momentum, and the total (spheres, FE nodes, free bar nodes) stays what it was."""
    text = RC_CASE
    start, stop = text.index("[impactor]"), text.index("[[output.monitors]]")
    text = text[:start] + text[stop:]
    text = text.replace("[dem]\n", "[dem]\ninitial_velocity = [0.5, -0.2, 0.3]\n", 1)
    case = tmp_path / "case.toml"
    case.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--quiet", "--set", "run.duration=2e-5"]) == 0
    h = read_history(out / "history.csv")
    p = np.column_stack([h["momentum_x"], h["momentum_y"], h["momentum_z"]])
    s = json.loads((out / "summary.json").read_text())["coupled"]
    assert s["reinforcement"]["bonds"] > 0 and h["rebar_elastic_energy"].max() > 0
    assert h["rebar_kinetic_energy"][-1] < 0.5 * h["rebar_kinetic_energy"][0]      # the bars gave momentum away
    np.testing.assert_allclose(p, np.broadcast_to(p[0], p.shape), atol=1e-12 * np.abs(p[0]).max())


@pytest.mark.parametrize("element", ["hex8", "tet4"])
def test_reinforced_fe_run(tmp_path, element):
    """FE only: every bar node embedded; the bars' springs lower the reported stable step; the steel's mass is in
    the nodes' and, with gravity, in their weight."""
    from femdem.case.builder import build
    from femdem.case.load import load_case

    text = FE_RC_CASE.replace("[fem]\n", f'[fem]\nelement = "{element}"\n', 1)
    case = tmp_path / "case.toml"
    case.write_text(text.replace("[run]\n", "[run]\ngravity = [0.0, 0.0, -9.81]\n", 1))
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    rb = s["fem"]["reinforcement"]
    assert rb["embedded_nodes"] == rb["nodes"] and rb["bonds"] == 0 and rb["max_stress"] > 0
    plain = tmp_path / "plain.toml"
    plain.write_text(FE_CASE.replace("[fem]\n", f'[fem]\nelement = "{element}"\n', 1))
    assert main(["run", str(plain), "--out", str(tmp_path / "p"), "--quiet"]) == 0
    p = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert s["dt_critical"] == s["fem"]["dt_critical"] < p["dt_critical"]
    built = build(load_case(case))
    model = built.parts[0].model
    steel = 7850.0 * np.pi * 0.003**2 * 0.2
    np.testing.assert_allclose(model.node_mass.sum(), 2400.0 * 0.2 * 0.02 * 0.02 + steel, rtol=1e-12)
    fz = sum(load.values[load.dofs % 3 == 2].sum() for load in model.loads)
    np.testing.assert_allclose(fz, -9.81 * model.node_mass.sum(), rtol=1e-12)


def test_layers_in_a_dem_specimen(tmp_path):
    """Layers span the packing's box in a DEM-only run; every bar bonded, none embedded."""
    case = tmp_path / "case.toml"
    case.write_text(DEM_CASE.replace("[output]", """
[[reinforcement.layers]]
direction = "z"
normal = "x"
value = 0.006
spacing = 0.005
diameter = 0.002
cover = 0.002

[output]""").replace("duration = 1.2e-4", "duration = 2e-5"))
    assert main(["run", str(case), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    rb = json.loads((tmp_path / "out" / "summary.json").read_text())["dem"]["reinforcement"]
    assert rb["bars"] == 2 and rb["embedded_nodes"] == 0 and rb["bonds"] > 0


@pytest.mark.parametrize("old, new, message", [
    ("diameter = 0.003", "diameter = 0.05", "reinforcement: the bars take the place of"),
    ("end = [0.006, 0.006, 0.023]", "end = [0.006, 0.006, 0.06]", "axis leaves the body near (0.006, 0.006, 0.0"),
    ("[[reinforcement.bars]]", "[reinforcement]\nsegment = 1e-9\n\n[[reinforcement.bars]]",
     "reinforcement.segment = 1e-09 m cuts the bars into"),
])
def test_bad_reinforced_dem_case(tmp_path, capsys, old, new, message):
    assert DEM_RC_CASE.count(old) == 1
    err = _bad(tmp_path, capsys, DEM_RC_CASE.replace(old, new))
    assert message in err, err


@pytest.mark.parametrize("old, new, message", [
    ("diameter = 0.006", "diameter = 6", "reinforcement.bars.0: its surface leaves the body near (0, 0.01, 0.01) m "
     "(diameter 6 m"),
    ("start = [0.0, 0.01, 0.01]\nend = [0.2, 0.01, 0.01]", "start = [0.0, 0.01, 0.002]\nend = [0.2, 0.01, 0.002]",
     "its surface leaves the body near (0, 0.01, 0.002) m"),
    ("diameter = 0.006", "diamter = 0.006", "reinforcement.bars.0.diamter: unknown key (did you mean `diameter`?)"),
    ("[[reinforcement.bars]]", "[reinforcement]\nsteel = { yield_strength = 500.0 }\n\n[[reinforcement.bars]]",
     "reinforcement.steel.yield_strength = 500: below 1e+07 Pa"),
    ("start = [0.0, 0.01, 0.01]", "start = [0.0, 10.0, 10.0]", "are the coordinates in metres?"),
])
def test_bad_reinforced_fe_case(tmp_path, capsys, old, new, message):
    """A diameter in millimetres, a bar whose surface leaves the concrete, a misspelt key (named, not reported as
    the missing one), a yield stress in MPa, coordinates in millimetres."""
    assert FE_RC_CASE.count(old) == 1
    err = _bad(tmp_path, capsys, FE_RC_CASE.replace(old, new))
    assert message in err, err


def test_a_bar_sticking_out_of_the_mesh_is_refused(tmp_path, capsys):
    """One segment with an embedded and a free node: the free node lies outside the body."""
    text = FE_RC_CASE.replace("end = [0.2, 0.01, 0.01]", "end = [0.25, 0.01, 0.01]").replace(
        "[[reinforcement.bars]]", "[reinforcement]\nsegment = 0.1\n\n[[reinforcement.bars]]")
    err = _bad(tmp_path, capsys, text)
    assert "reinforcement.bars.0 leaves the body near (0.25, 0.01, 0.01) m" in err, err


def test_a_restart_needs_the_same_reinforcement(tmp_path, capsys):
    """A checkpoint without bars for a case with them, with bars for a case without, or with other bars: one line,
    exit status 2."""
    plain, rc = tmp_path / "plain.toml", tmp_path / "rc.toml"
    plain.write_text(FE_CASE)
    rc.write_text(FE_RC_CASE)
    assert main(["run", str(plain), "--out", str(tmp_path / "p"), "--quiet"]) == 0
    assert main(["run", str(rc), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    capsys.readouterr()
    for case, ck in ((rc, "p"), (plain, "r")):
        rc_ = main(["run", str(case), "--out", str(tmp_path / "x"), "--quiet", "--restart",
                    str(tmp_path / ck / "checkpoint.npz"), "--set", "run.duration=8e-5"])
        err = capsys.readouterr().err
        assert rc_ == 2 and "written for another case (reinforcement differs)" in err and "Traceback" not in err, err
    other = tmp_path / "other.toml"
    other.write_text(FE_RC_CASE.replace("diameter = 0.006", "diameter = 0.008"))
    rc_ = main(["run", str(other), "--out", str(tmp_path / "y"), "--quiet", "--restart",
                str(tmp_path / "r" / "checkpoint.npz"), "--set", "run.duration=8e-5"])
    err = capsys.readouterr().err
    assert rc_ == 2 and "(reinforcement.bars.0.diameter differs)" in err, err


def test_the_checkpoint_guards_the_bars_behind_the_case_text(tmp_path):
    """The case text is compared first; behind it the bars' own record (nodes, bonded spheres, law parameters)
    refuses a checkpoint whose bars differ, e.g. when a default changed between versions."""
    from femdem.case.builder import build
    from femdem.case.load import load_case
    from femdem.errors import InputError

    rc = tmp_path / "rc.toml"
    rc.write_text(FE_RC_CASE)
    assert main(["run", str(rc), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    ck = dict(read_checkpoint(tmp_path / "r" / "checkpoint.npz"))
    build(load_case(rc), checkpoint=ck)                          # the same bars: accepted
    ck["rebar/geometry"] = ck["rebar/geometry"].copy()
    ck["rebar/geometry"][-2] *= 1.01                            # another rib height, say
    with pytest.raises(InputError, match="reinforcement .bars, bonds, steel or bond law. differs"):
        build(load_case(rc), checkpoint=ck)
    del ck["rebar/geometry"]
    with pytest.raises(InputError, match="the checkpoint holds no reinforcement"):
        build(load_case(rc), checkpoint=ck)
