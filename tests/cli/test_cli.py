"""CLI surface: commands listed, one-line errors with exit status 2, nothing written on bad input."""

import subprocess
import sys

import pytest

from case_texts import FE_CASE
from femdem.cli import main


def run_cli(*args):
    proc = subprocess.run([sys.executable, "-m", "femdem.cli", *args], capture_output=True, text=True)
    return proc.returncode, proc.stdout, proc.stderr


def test_help_lists_every_command():
    rc, out, _ = run_cli("--help")
    assert rc == 0
    for cmd in ("run", "demo", "study", "calibrate", "pack", "bench"):
        assert cmd in out
    rc, out, _ = run_cli("study", "--help")
    assert "uniaxial" in out


def test_study_help_lists_its_options():
    # every --set key with its default, and the --quick value where it differs
    from femdem.studies.reflection import FULL

    rc, out, _ = run_cli("study", "reflection", "--help")
    assert rc == 0
    lines = out.split("study options (--set KEY=VALUE", 1)[1].splitlines()[1:]
    assert [ln.split(" = ")[0].strip() for ln in lines if " = " in ln] == list(FULL)
    assert "  packing = 'lattice'" in out and "  ratio = 4.0   (--quick: 3.0)" in out


@pytest.mark.parametrize("args, message", [
    (["--poisson", "0.6"], "--poisson = 0.6: must be in [0, 0.5)"),
    (["--young", "-3e10"], "--young = -3e+10: must be > 0"),
    (["--tensile-strength", "0"], "--tensile-strength = 0: must be > 0"),
    (["--gamma", "0.8"], "--gamma = 0.8: must be >= 1"),
    (["--compressive-strength", "1e6"], "must be > the tensile strength"),
    (["--pack", "/nonexistent/pack.txt"], "packing file not found"),
    (["--surface-factor", "0.5"], "--surface-factor = 0.5: must be >= 1, 'auto' or 'flexural'"),
    (["--surface-factor", "big"], "--surface-factor = 'big': must be a number >= 1, 'auto' or 'flexural'"),
    (["--friction-angle", "steep"], "--friction-angle = 'steep': must be an angle in degrees or 'auto'"),
    (["--friction-angle", "95"], "--friction-angle = 95: must be in [0, 90) degrees"),
    (["--biaxial-strength", "44e6"], "--biaxial-strength: only with --friction-angle auto"),
    (["--friction-angle", "auto", "--biaxial-strength", "30e6"], "must lie between f_c and 2 f_c"),
    (["--damping", "1.5"], "--damping = 1.5: must be in [0, 1)"),
    (["--fracture-energy", "-5"], "--fracture-energy = -5: must be a fracture energy > 0 [N/m] or 'mc2010'"),
    (["--fracture-energy", "tough"], "--fracture-energy = tough: must be a fracture energy > 0"),
    (["--fracture-energy", "140", "--friction-angle", "auto"], "--fracture-energy with --friction-angle auto"),
    (["--fracture-energy", "140"], "--fracture-energy: with the moment transfer elastic to rupture"),
])
def test_calibrate_bad_input(tmp_path, capsys, args, message):
    base = {"--young": "34e9", "--poisson": "0.2", "--tensile-strength": "3.2e6", "--compressive-strength": "38e6"}
    base.update(zip(args[::2], args[1::2]))
    argv = ["calibrate", "--quiet", "--out", str(tmp_path / "p.toml")] + [f"{k}={v}" for k, v in base.items()]
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p.toml").exists()


@pytest.mark.parametrize("content, message", [
    ("0 0 0 0.01\n0.1 0 0 abc\n", "'abc' is not a number"),
    ("0 0 0\n", "expected 4 columns"),
    ("0 0 0 nan\n", "non-finite"),
    ("# only a comment\n", "holds no sphere"),
    ("0 0 0 -0.01\n", "must be > 0"),
    ("0 0 0 0.01\n0.001 0 0 0.01\n", "overlap"),
])
def test_bad_packing_file(tmp_path, content, message):
    pack = tmp_path / "pack.txt"
    pack.write_text(content)
    out = tmp_path / "study"
    rc, _, err = run_cli("study", "uniaxial", "--quick", "--quiet", "--pack", str(pack), "--out", str(out))
    assert rc == 2
    assert message in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err
    assert not out.exists()


def test_unknown_study_option_suggests(tmp_path, capsys):
    rc = main(["study", "uniaxial", "--quick", "--quiet", "--set", "tension_rat=0.1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "did you mean 'tension_rate'" in err
    assert not (tmp_path / "o").exists()


def test_failed_run_keeps_previous_results(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    rc = main(["study", "uniaxial", "--quick", "--quiet", "--set", "bogus=1", "--out", str(out)])
    assert rc == 2
    assert (out / "summary.json").read_text() == "{}"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".o.tmp")]


def test_params_file_errors(tmp_path, capsys):
    bad = tmp_path / "p.toml"
    bad.write_text("[dem]\nyoung_de = 3e10\nstiffnes_ratio = 0.2\n")
    rc = main(["study", "uniaxial", "--quick", "--quiet", "--params", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "unknown key dem.stiffnes_ratio (did you mean 'stiffness_ratio'?)" in err
    bad.write_text("[dem\n")
    rc = main(["study", "uniaxial", "--quick", "--quiet", "--params", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "malformed TOML" in err and len(err.strip().splitlines()) == 1


def _one_line_error(capsys, rc):
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_out_never_destroys_what_femdem_did_not_write(tmp_path, capsys, monkeypatch):
    """--out on a plain file, on a folder of the user's files or on the current folder: refused, all kept."""
    case = tmp_path / "case.toml"
    case.write_text(FE_CASE)
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    err = _one_line_error(capsys, main(["run", str(case), "--out", str(notes), "--quiet"]))
    assert "is a file" in err and notes.read_text() == "mine"
    err = _one_line_error(capsys, main(["study", "patch", "--quick", "--quiet", "--out", str(tmp_path)]))
    assert "did not write" in err and notes.read_text() == "mine" and case.read_text() == FE_CASE
    monkeypatch.chdir(tmp_path)
    err = _one_line_error(capsys, main(["run", str(case), "--out", ".", "--quiet"]))
    assert "holds the current folder" in err and sorted(p.name for p in tmp_path.iterdir()) == ["case.toml",
                                                                                                "notes.txt"]


def test_out_replaces_an_earlier_output_and_fills_an_empty_folder(tmp_path, capsys):
    """A folder femdem wrote is replaced by the next run into it; an empty folder is used; the folder gets the
    usual permissions (the umask's, not the temporary folder's owner-only ones)."""
    import os
    import stat

    from femdem.io.output import MARKER

    case = tmp_path / "case.toml"
    case.write_text(FE_CASE)
    out = tmp_path / "out"
    out.mkdir()
    old = os.umask(0o022)
    try:
        assert main(["run", str(case), "--out", str(out), "--quiet"]) == 0
    finally:
        os.umask(old)
    assert (out / MARKER).is_file() and (out / "summary.json").is_file()
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    (out / "summary.json").write_text("{}")
    assert main(["run", str(case), "--out", str(out), "--quiet"]) == 0
    assert (out / "summary.json").read_text() != "{}"


def test_bad_study_option_leaves_no_folders(tmp_path, capsys):
    out = tmp_path / "a" / "b" / "c"
    _one_line_error(capsys, main(["study", "patch", "--quick", "--quiet", "--set", "stepz=10", "--out", str(out)]))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("study, option, message", [
    ("bending", "across=2", "--set across=2: must be integers >= 3"),
    ("bending", "length=0.1", "--set length=0.1: must be > 4 zone_margin thickness"),
    ("slab", "params=/nonexistent/p.toml", "not found"),
])
def test_study_bad_options(tmp_path, capsys, study, option, message):
    out = tmp_path / "o"
    err = _one_line_error(capsys, main(["study", study, "--quick", "--quiet", "--set", option, "--out", str(out)]))
    assert message in err and not out.exists()


def test_study_prints_its_headline_figures(tmp_path, capsys):
    """The JSON line of `femdem study` carries the top-level numbers and the study's nested headline figures."""
    import json

    from femdem.studies import patch

    assert main(["study", "patch", "--quick", "--quiet", "--out", str(tmp_path / "p")]) == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[0])
    summary = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert patch.HEADLINE == ("energy_drift",)
    assert line["energy_drift"] == summary["energy_drift"] and line["force_residual"] == summary["force_residual"]
    assert "variants" not in line


def test_out_replaces_outputs_from_before_the_marker_and_keeps_setgid(tmp_path, capsys):
    """A folder with a summary.json (or a run.log beside a case.toml) and no marker is an earlier output; an
    output folder inside a setgid folder keeps the bit, as mkdir would."""
    import os
    import stat

    case = tmp_path / "case.toml"
    case.write_text(FE_CASE)
    old = tmp_path / "old"
    old.mkdir()
    (old / "summary.json").write_text("{}")
    assert main(["run", str(case), "--out", str(old), "--quiet"]) == 0
    assert (old / "summary.json").read_text() != "{}"
    failed = tmp_path / "failed"
    failed.mkdir()
    (failed / "run.log").write_text("")
    (failed / "case.toml").write_text("")
    assert main(["run", str(case), "--out", str(failed), "--quiet"]) == 0
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o2775)
    if not stat.S_IMODE(shared.stat().st_mode) & stat.S_ISGID:
        return                                   # the file system ignores setgid here
    assert main(["run", str(case), "--out", str(shared / "o"), "--quiet"]) == 0
    assert (shared / "o").stat().st_mode & stat.S_ISGID
