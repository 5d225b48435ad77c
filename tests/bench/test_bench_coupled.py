"""``femdem bench coupled``: the JSON contract, consistent figures, one-line errors. Correctness only: nothing
here looks at a time's size."""

from __future__ import annotations

import json

import pytest

from femdem.cli import main


def _bench(capsys, *extra):
    rc = main(["bench", "coupled", "--case", "patch", "--steps", "6", "--batches", "2", *extra])
    assert rc == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_patch_block_per_variant(capsys):
    from femdem.studies.patch import QUICK, build_block

    out = _bench(capsys, "--variants", "exact,relaxed_diagonal")
    br, fe, dem, _ = build_block(dict(QUICK))
    assert out["spheres"] == dem.n_particles and out["coupled_spheres"] == br.n_coupled
    assert out["fe_elements"] == fe.n_elems and out["threads"] == 1 and out["clock"] == "cpu"
    assert list(out["variants"]) == ["exact", "relaxed_diagonal"]
    for name, r in out["variants"].items():
        assert r["steps"] == 6
        assert 0.0 < r["multiplier_seconds"] < r["step_seconds"] <= r["step_seconds_mean"] * (1 + 1e-12)
        assert r["multiplier_share"] == pytest.approx(r["multiplier_seconds"] / r["step_seconds"], rel=1e-12)
        assert out["multiplier_share"][name] == r["multiplier_share"]
        assert r["isolated_seconds"] > 0.0
    exact, rd = out["variants"]["exact"], out["variants"]["relaxed_diagonal"]
    # exact factorises the overlap's matrix and runs a fused step; relaxed_diagonal neither
    assert exact["overlap_nodes"] > 0 and exact["factor_entries"] >= 3 * exact["overlap_nodes"]
    assert exact["four_kernels_seconds"] > 0.0
    assert rd["factor_entries"] is None and "four_kernels_seconds" not in rd


def test_slab_study_case_is_the_studys_full_size_model(capsys):
    """``--case slab-study`` times the study's own coupled model: its full FE slab (the DE-only core's elements
    removed) and the run's step, impactor included."""
    from femdem.studies.slab import parse_options

    assert main(["bench", "coupled", "--case", "slab-study", "--steps", "2", "--batches", "1",
                 "--variants", "diagonal"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    o = parse_options({}, False)
    h = o["elem_size"]
    count = lambda length: round(length / h)
    core = count(2 * (o["core_factor"] * (o["impactor_radius"] + o["thickness"])))     # DE-only core, elements
    assert out["fe_elements"] == count(o["thickness"]) * (count(o["length"]) * count(o["width"]) - core * core)
    assert 0 < out["coupled_spheres"] < out["spheres"]
    r = out["variants"]["diagonal"]
    assert r["steps"] == 2 and 0.0 < r["multiplier_seconds"] < r["step_seconds"]


def test_wall_clock_with_two_threads(capsys):
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one Numba thread only")
    try:
        out = _bench(capsys, "--variants", "diagonal", "--threads", "2")
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert out["clock"] == "wall" and out["threads"] == 2


@pytest.mark.parametrize("args, message", [
    (["--variants", "exact,nope"], "--variants: 'nope' is not a multiplier variant"),
    (["--variants", ","], "--variants: name at least one"),
    (["--steps", "0"], "--steps and --batches must be >= 1"),
    (["--steps", "2", "--batches", "3"], "--steps = 2: must be >= --batches = 3"),
    (["--threads", "0"], "--threads = 0: must be in 1.."),
    (["--threads", "2", "--clock", "cpu"], "--clock cpu with --threads 2"),
    (["--case", "block", "--block", "5", "2"], "--block 5 2: need N >= C + 2, C >= 1 and N - C even"),
    (["--case", "block", "--radius", "0.01"], "--radius 0.01: the spheres must be smaller than the elements"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    import numba

    if "--threads" in args and numba.config.NUMBA_NUM_THREADS < 2 and args[args.index("--threads") + 1] == "2":
        pytest.skip("one Numba thread only")
    assert main(["bench", "coupled", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
