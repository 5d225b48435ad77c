"""Bad input: one line on stderr naming file, key, value and rule; exit status 2; no traceback; no output."""

import pytest

from femdem.cli import main

from case_texts import DEM_CASE, FE_CASE


def run_bad(tmp_path, capsys, case_path, *extra):
    out = tmp_path / "out"
    rc = main(["run", str(case_path), "--out", str(out), "--quiet", *extra])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert not out.exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith((".out", "out."))]
    return err.strip()


@pytest.mark.parametrize("edit, message", [
    # out of range, the issue's own example
    (("gamma = 1.05", "gamma = 0.8"), "case.toml: dem.gamma = 0.8: must be ≥ 1"),
    # unknown key, with a suggestion
    (("gamma = 1.05", "gama = 1.5"), "case.toml: dem.gama: unknown key (did you mean `gamma`?)"),
    # wrong type: a string is not a number
    (("gamma = 1.05", 'gamma = "1.5"'), 'case.toml: dem.gamma = "1.5": must be a number'),
    (("frames = 4", "frames = 2.5"), "case.toml: output.frames = 2.5: must be an integer"),
    (("links = true", "links = 1"), "case.toml: output.links = 1: must be true or false"),
    # a vector of the wrong length, a value outside a list of choices
    (("hi = [0.012, 0.012, 0.024]", "hi = [0.012, 0.024]"),
     "case.toml: dem.packing.region.hi = [0.012, 0.024]: must have 3 entries, has 2"),
    (('fixed = ["x", "y", "z"]', 'fixed = ["w"]'), "case.toml: supports.0.fixed.0 = \"w\": must be one of 'x', 'y' or 'z'"),
    # rules across keys
    (("duration = 1.2e-4", "duration = -1.0"), "case.toml: run.duration = -1: must be > 0"),
    (("hi = [0.012, 0.012, 0.024]", "hi = [0.012, -0.012, 0.024]"),
     "case.toml: dem.packing.region.hi = [0.012, -0.012, 0.024]: must be > lo on every axis"),
    (("[run]", "[coupling]\nmultiplyer = \"exact\"\n[run]"),
     "case.toml: coupling.multiplyer: unknown key (did you mean `multiplier`?)"),
    (("[run]", "[coupling]\nlayers = 2\n[run]"), "case.toml: coupling = {...}: needs both a [dem] and a [fem] section"),
    (("[run]\n", "[run]\nsteps = 10\n"), "case.toml: run.steps: unknown key"),
    # regions that do not intersect what they should hold
    (("hi = [1, 1, 0.0015]", "hi = [1, 1, -0.5]"), "case.toml: supports.0.region: box selects no sphere of [dem]"),
    # a time step above the stable limit, given by hand
    (("checkpoint_every = 200", "checkpoint_every = 200\ndt = 1e-5"),
     "case.toml: run.dt = 1e-05: must be ≤ the stable limit"),
])
def test_bad_dem_case(tmp_path, capsys, write_case, edit, message):
    old, new = edit
    assert old in DEM_CASE
    path = write_case(DEM_CASE.replace(old, new, 1))
    err = run_bad(tmp_path, capsys, path)
    assert message in err, err
    assert str(path) in err or err.startswith("femdem: error: case.toml") or "case.toml" in err


def test_malformed_toml_names_the_line(tmp_path, capsys, write_case):
    path = write_case(DEM_CASE.replace("gamma = 1.05", "gamma = = 1.05"))
    err = run_bad(tmp_path, capsys, path)
    line = DEM_CASE.splitlines().index("gamma = 1.05") + 1
    assert f"case.toml:{line}: malformed TOML" in err, err


@pytest.mark.parametrize("edit, message", [
    (('region = { shape = "box", lo = [0.0, 0.0, 0.0], hi = [0.012, 0.012, 0.024] }\nradius = 1.2e-3',
      'file = "missing.txt"'), 'case.toml: dem.packing.file = "missing.txt": packing file not found ('),
    (("gamma = 1.05", 'params = "nowhere.toml"'), 'case.toml: dem.params = "nowhere.toml": parameter file not found ('),
])
def test_missing_files(tmp_path, capsys, write_case, edit, message):
    path = write_case(DEM_CASE.replace(*edit))
    assert message in run_bad(tmp_path, capsys, path)


def test_missing_and_unreadable_case(tmp_path, capsys):
    assert "nope.toml: case file not found" in run_bad(tmp_path, capsys, tmp_path / "nope.toml")
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b"[run]\nduration = 1.0 # \xe9t\xe9\n")
    assert "latin1.toml: cannot read (UnicodeDecodeError" in run_bad(tmp_path, capsys, bad)


def test_set_override_is_named(tmp_path, capsys, write_case):
    path = write_case(DEM_CASE)
    err = run_bad(tmp_path, capsys, path, "--set", "dem.gamma=0.8")
    assert err.endswith("--set dem.gamma=0.8: must be ≥ 1"), err
    err = run_bad(tmp_path, capsys, path, "--set", "run.durations=1")
    assert "--set run.durations=1: unknown key (did you mean `duration`?)" in err


def test_fe_case_errors(tmp_path, capsys, write_case):
    err = run_bad(tmp_path, capsys, write_case(FE_CASE.replace("[output]", "[output]\nfe = true\n[dem.packing]\nradius = 1.0\n", 1)))
    assert "dem.packing.file" in err or "dem" in err
    err = run_bad(tmp_path, capsys, write_case(FE_CASE.replace("value = 0.0", "value = 5.0")))
    assert "supports.0.region: plane selects no node of [fem]" in err
    err = run_bad(tmp_path, capsys, write_case(FE_CASE.replace("duration = 4e-5", "duration = 4e-5\ndt = 1e-3")))
    assert "run.dt = 0.001: must be ≤ the stable limit" in err
    err = run_bad(tmp_path, capsys, write_case(FE_CASE.replace("poisson", "poisson").replace(
        "elem_size = 0.01 }", "elem_size = 0.01 }\npoisson = 0.5")))
    assert "case.toml: fem.poisson = 0.5: must be < 0.5" in err


def test_debug_shows_the_traceback(tmp_path, write_case):
    from femdem.errors import InputError

    with pytest.raises(InputError):
        main(["run", str(write_case(DEM_CASE.replace("gamma = 1.05", "gamma = 0.8"))), "--debug", "--quiet",
              "--out", str(tmp_path / "o")])


@pytest.mark.parametrize("value, message", [
    ('"."', 'fem.mesh = ".": must name a mesh file, not a folder ('),
    ('""', 'fem.mesh = "": must name a mesh file, not a folder ('),
    ('"nope.msh"', 'case.toml: fem.mesh = "nope.msh": mesh file not found ('),
])
def test_bad_mesh_path(tmp_path, capsys, write_case, value, message):
    box = "box = { lo = [0.0, 0.0, 0.0], hi = [0.2, 0.02, 0.02], elem_size = 0.01 }"
    assert box in FE_CASE
    err = run_bad(tmp_path, capsys, write_case(FE_CASE.replace(box, f"mesh = {value}")))
    assert message in err, err
