"""``femdem bench dem``: the JSON contract, the interaction count, intact strained links, thread-count
determinism, the memory goal and one-line errors. Correctness only: nothing here looks at a time."""

from __future__ import annotations

import json


import numba  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from femdem.bench.dem import bytes_per_interaction_step  # noqa: E402
from femdem.cli import main  # noqa: E402

GAMMA = 1.5


@pytest.fixture(scope="module")
def pack(tmp_path_factory):
    """A jittered 8 x 7 x 6 cubic lattice (336 spheres, spacing 2 mm, radii 0.85..0.95 mm)."""
    rng = np.random.default_rng(3)
    g = np.stack(np.meshgrid(np.arange(8), np.arange(7), np.arange(6), indexing="ij"), -1).reshape(-1, 3)
    x = 0.002 * g + rng.uniform(-5e-5, 5e-5, g.shape)
    r = rng.uniform(0.00085, 0.00095, len(g))
    path = tmp_path_factory.mktemp("bench") / "lattice.txt"
    np.savetxt(path, np.column_stack([x, r]), header="x y z r [m]")
    return path, x, r


def _bench(capsys, path, *extra):
    rc = main(["bench", "dem", "--pack", str(path), "--gamma", str(GAMMA), "--steps", "4", "--repeats", "2",
               *extra])
    assert rc == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_json_has_the_contract_keys_and_counts_every_link(capsys, pack):
    path, x, r = pack
    out = _bench(capsys, path)
    for key in ("spheres", "interactions", "steps", "seconds", "ns_per_interaction_step", "compile_seconds"):
        assert key in out
    assert out["spheres"] == len(r) and out["steps"] == 4
    # brute-force link count: pairs with D <= gamma (R_a + R_b)
    pairs = cKDTree(x).query_pairs(2 * GAMMA * r.max(), output_type="ndarray")
    d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    n_links = int(np.count_nonzero(d <= GAMMA * (r[pairs[:, 0]] + r[pairs[:, 1]])))
    assert out["links"] == n_links
    # gamma > 1 + skin: every pair near contact is linked, so the interactions are exactly the links
    assert out["contacts"] == 0 and out["interactions"] == out["links"]
    np.testing.assert_allclose(out["ns_per_interaction_step"],
                               out["seconds"] / (out["steps"] * out["interactions"]) * 1e9, rtol=1e-12)
    assert out["seconds"] == min(out["seconds_batches"]) and len(out["seconds_batches"]) == 2


def test_every_link_is_strained_and_none_breaks(capsys, pack):
    out = _bench(capsys, pack[0])
    assert out["links_broken"] == 0
    assert out["links_strained_fraction"] == 1.0
    assert 0.0 < out["max_link_force_over_limit"] < 1.0


def test_results_are_bitwise_identical_whatever_the_thread_count(capsys, pack, monkeypatch):
    limit = numba.config.NUMBA_NUM_THREADS
    if limit < 2:
        pytest.skip("one Numba thread only: nothing to compare")
    monkeypatch.setattr("femdem.threads.SERIAL_BELOW", 0)   # the small test packing would otherwise run serially
    saved = numba.get_num_threads()
    try:
        sums = {t: _bench(capsys, pack[0], "--threads", str(t))["checksum"] for t in sorted({1, min(2, limit), limit})}
    finally:
        numba.set_num_threads(saved)
    assert len(set(sums.values())) == 1, sums


def test_the_three_numberings_run_the_same_links_and_the_curve_keeps_them_close(capsys, pack):
    """--order morton / given / shuffled: the same links and the same strain (each sphere keeps its velocity);
    the median row distance of a link's spheres: the lattice's given order is already local, a shuffle is not."""
    out = {o: _bench(capsys, pack[0], "--order", o, "--no-breakdown") for o in ("morton", "given", "shuffled")}
    assert len({o["links"] for o in out.values()}) == 1 and {o["order"] for o in out.values()} == set(out)
    force = {o["max_link_force_over_limit"] for o in out.values()}
    assert max(force) - min(force) < 1e-9 * max(force)
    gap = {k: o["link_row_distance_median"] for k, o in out.items()}
    assert gap["morton"] <= 0.2 * gap["shuffled"] and gap["given"] <= 0.2 * gap["shuffled"], gap


def test_a_larger_velocity_breaks_links_and_says_so(capsys, pack):
    out = _bench(capsys, pack[0], "--velocity", "50")
    assert out["links_broken"] > 0


def test_memory_held_meets_the_goal(capsys, pack):
    out = _bench(capsys, pack[0])
    assert out["bytes_per_sphere"] <= 400.0 and out["bytes_per_link"] <= 250.0


def test_byte_count_of_a_link_step():
    cost = bytes_per_interaction_step(1000, 7000)
    assert cost["per_link"] == 345 and cost["per_sphere"] == 363
    np.testing.assert_allclose(cost["per_link_step"], 345 + 363 / 7.0)


@pytest.mark.parametrize("args, message", [
    (["--steps", "0"], "--steps = 0"),
    (["--gamma", "0.9"], "--gamma = 0.9"),
    (["--threads", "0"], "--threads = 0"),
])
def test_bad_input_is_one_line_and_status_2(capsys, pack, args, message):
    rc = main(["bench", "dem", "--pack", str(pack[0]), *args])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1


def test_missing_pack_is_one_line(capsys, tmp_path):
    rc = main(["bench", "dem", "--pack", str(tmp_path / "none.txt")])
    err = capsys.readouterr().err
    assert rc == 2 and "packing file not found" in err
