"""Helpers shared by the case tests: a run that must fail with one line, and the bitwise-restart check."""

import numpy as np

from femdem.cli import main
from femdem.io.checkpoint import read_checkpoint


def bad_run(tmp_path, capsys, text: str) -> str:
    """Run `text` as a case: exit status 2, one line on stderr, no traceback, no output folder; the line."""
    case = tmp_path / "case.toml"
    case.write_text(text)
    out = tmp_path / "out"
    rc = main(["run", str(case), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists() and not list(tmp_path.glob(".out.tmp-*"))
    return err


def assert_same_checkpoint(a, b) -> None:
    """Two checkpoints hold the same arrays, bit for bit (the case text aside)."""
    assert set(a) == set(b)
    for key in a:
        if key != "case":
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def restart_halfway(case, full_out, tmp_path, interval: float):
    """Run `case` for half the steps of the run in `full_out`, restart to the end; assert the final checkpoint
    equals the full run's array by array. Returns the halfway checkpoint and the restarted run's folder."""
    full = read_checkpoint(full_out / "checkpoint.npz")
    n, dt = int(full["step"]), float(full["dem/dt"] if "dem/dt" in full else full["fem/dt"])
    half = tmp_path / "half"
    assert main(["run", str(case), "--out", str(half), "--quiet", "--set", f"run.duration={(n // 2) * dt!r}",
                 "--set", f"output.interval={interval!r}"]) == 0
    mid = read_checkpoint(half / "checkpoint.npz")
    assert int(mid["step"]) == n // 2
    rest = tmp_path / "rest"
    assert main(["run", str(case), "--out", str(rest), "--quiet", "--restart", str(half / "checkpoint.npz")]) == 0
    assert_same_checkpoint(read_checkpoint(rest / "checkpoint.npz"), full)
    return mid, rest
