"""The current tables of docs/benchmarks.md, built from the JSON lines the benchmarks wrote.

    python benchmarks/report.py           # rewrite the page between <!-- report:begin --> and <!-- report:end -->
    python benchmarks/report.py --check   # exit 1 if the page differs from what the files give

Each table says which file its rows come from and how the rows were chosen (the latest code per size or case:
the files are in time order), so the page cannot drift from the measurements. Files that predate
`femdem bench ... --record` carry their provenance in this module's SOURCES (date, threads, command) or, for
figures that were only ever written into the page, in `transcribed_2026-12.jsonl` with the page they came from
(today only its FEM rows are shown: packing, calibration and reinforcement are recorded by `femdem bench pack`,
`calibrate` and `rebar`).
The history those files also hold is in docs/notes/benchmarks-2026-12.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAGE = ROOT / "docs" / "benchmarks.md"
BEGIN, END = "<!-- report:begin -->", "<!-- report:end -->"

DEM_YADE = "dem_yade_2026-12-15.jsonl"
DEM_SCALING = "dem_scaling_prefetch_2026-12-15.json"
COUPLED_SHARE = "coupled_share_2026-12-15.jsonl"
ADAPTIVE_CONVERSION = "adaptive_conversion_2026-12-20.jsonl"
TRANSCRIBED = "transcribed_2026-12.jsonl"
FEM_RECORDS = "fem_2026-12-20.jsonl"          # `femdem bench fem ... --record`
PACK_RECORDS = "pack_2026-12-21.jsonl"        # `femdem bench pack ... --record`
CALIBRATE_RECORDS = "calibrate_2026-12-21.jsonl"
REBAR_RECORDS = "rebar_2026-12-21.jsonl"
DEM_ORDER = "dem_order_2026-12-21.jsonl"      # `femdem bench dem --order ... --record`, the orders alternated
DEM_MPI = "dem_mpi_2026-12-21.jsonl"          # `[mpiexec -n 2] femdem bench dem ... --record`, alternated
# the slab study's summaries hold no thread count or date: given here, from the runs' commands
SLAB_STUDIES = [
    ("results/slab_study_2026-12-14.json", 1, "2026-12-14", "NUMBA_NUM_THREADS=1 femdem study slab"),
    ("results/slab_study_2threads_2026-12-14.json", 2, "2026-12-14", "NUMBA_NUM_THREADS=2 femdem study slab"),
    ("results/slab_study_2threads_fma_2026-12-14.json", 2, "2026-12-15", "NUMBA_NUM_THREADS=2 femdem study slab"),
    ("results/slab_study_2threads_prefetch_2026-12-15.json", 2, "2026-12-15",
     "NUMBA_NUM_THREADS=2 femdem study slab"),
    ("results/slab_study_2threads_session6_2026-12-15.json", 2, "2026-12-15",
     "NUMBA_NUM_THREADS=2 femdem study slab"),
    ("results/slab_study_substeps_auto_2026-12-20.json", 1, "2026-12-20",
     "NUMBA_NUM_THREADS=1 femdem study slab --set substeps=auto"),
    ("results/slab_study_substeps_auto_2threads_2026-12-20.json", 2, "2026-12-20",
     "NUMBA_NUM_THREADS=2 femdem study slab --set substeps=auto"),
    ("results/slab_study_substeps_auto_morton_2026-12-21.json", 1, "2026-12-21 (spheres in Morton order)",
     "NUMBA_NUM_THREADS=1 femdem study slab --set substeps=auto"),
]


def read_jsonl(name: str) -> list[dict]:
    path = HERE / name
    try:
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    except (OSError, json.JSONDecodeError) as exc:
        raise SystemExit(f"report: {path}: {exc}") from None


def read_json(name: str) -> dict:
    path = HERE / name
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise SystemExit(f"report: {path}: {exc}") from None


def table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def n(x) -> str:
    """An integer with thin-space thousands, as the rest of the docs write them."""
    return f"{int(x):,}".replace(",", " ")


def load(x) -> str:
    return "–" if x is None else f"{x:.1f}"


def dem_yade() -> str:
    """Per size and threading layer, every run of the latest code measured at that size."""
    rows = [r for r in read_jsonl(DEM_YADE) if r.get("code")]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["spheres"], r["threading_layer"]), []).append(r)
    body = []
    for (spheres, layer), runs in sorted(groups.items(), key=lambda kv: (-kv[0][0], kv[0][1])):
        latest = runs[-1]["code"]
        for r in (r for r in runs if r["code"] == latest):
            body.append([n(spheres), n(r["femdem_interactions"]), r["threads"], layer, f"{r['femdem_ns']:.1f}",
                         f"{r['yade_ns']:.1f}", f"**{r['ratio']:.3f}**", r["code"], load(r["load_average"])])
    return (f"### DEM step against YADE 2023.02a (`benchmarks/{DEM_YADE}`)\n\n"
            "ns per interaction-step, best of 3 alternated rounds; per size the runs of the latest code.\n"
            "Command: `python benchmarks/yade_side_by_side.py --pack P.txt --steps 100 --rounds 3 --threads 2`"
            " (date 2026-12-15).\n\n"
            + table(["spheres", "interactions", "threads", "threading layer", "femdem ns", "YADE ns",
                     "femdem/YADE", "code", "load"], body))


def dem_scaling() -> str:
    d = read_json(DEM_SCALING)
    body = [[n(r["spheres"]), n(r["interactions"]), f"{r['seconds_per_step']:.4g}",
             f"**{r['ns']:.1f}** ({r['ns_median']:.1f})", f"{r['bytes_per_sphere']:.0f}",
             f"{r['bytes_per_link']:.0f}", f"{r['peak_rss_mib']:.0f} ({r['peak_vs_goal']:.2f})",
             load(r["load_average"])] for r in d["rows"]]
    return (f"### DEM scaling and memory (`benchmarks/{DEM_SCALING}`)\n\n"
            f"{d['threads']} threads, best of 3 rounds (median batch in brackets); memory held per sphere and per "
            "link, peak RSS against the goal of 400 B/sphere + 250 B/link. Fitted exponent of time per step: "
            f"**{d['exponent_spheres']:.3f}** against spheres, {d['exponent_interactions']:.3f} against "
            "interactions. Command: `python benchmarks/scaling.py p10k.txt p30k.txt p100k.txt p300k.txt p1M.txt "
            "--threads 2 --rounds 3 --out-prefix benchmarks/dem_scaling_prefetch_2026-12-15` (date 2026-12-15, "
            "code 4f1ebed).\n\n"
            + table(["spheres", "interactions", "s/step", "ns/interaction-step", "held B/sphere", "held B/link",
                     "peak RSS MiB (/ goal)", "load"], body)
            + "\n\n![DEM scaling, 2 threads](../benchmarks/dem_scaling_prefetch_2026-12-15.png)")


def dem_order() -> str:
    """Every `femdem bench dem --order` record, each against the 'given' run of the same packing and thread count
    just before it (the orders alternate: given, morton, shuffled)."""
    body, given = [], {}
    for r in read_jsonl(DEM_ORDER):
        pack = Path(r["argv"][r["argv"].index("--pack") + 1]).name
        key = (pack, r["threads"])
        if r["order"] == "given":
            given[key] = r["ns_per_interaction_step"]
        ratio = r["ns_per_interaction_step"] / given[key] if key in given else float("nan")
        body.append([_when(r), f"`{pack}`", n(r["spheres"]), n(r["links"]), r["threads"], r["order"],
                     f"{r['link_row_distance_median']:.0f}",
                     f"**{r['ns_per_interaction_step']:.1f}** ({r['ns_per_interaction_step_median']:.1f})",
                     f"{ratio:.2f}", load(r["load_average"]), r["code"]])
    return (f"### Sphere order (recorded, `benchmarks/{DEM_ORDER}`)\n\n"
            "The DEM step on one packing numbered three ways: `given` (the file's order: YADE's `randomDensePack`, "
            "or `femdem pack`'s x-slab cells), `morton` (along a Z-order curve, what a case does), `shuffled`; the "
            "orders alternate, each against the `given` run just before it. Link gap: the median row distance of "
            "a link's two spheres. ns per interaction-step, best of 3 batches of 100 steps (median). Command: "
            "`femdem bench dem --pack P.txt --order O --threads T --record ...`; packings: `yade -n -x "
            "benchmarks/yade_pack.py` (p122k_yade.txt), `femdem pack box --size 0.097 0.097 0.097 --radius 0.001 "
            "--spread 0.25 --seed 1 --out p122k.txt`, the same with `--size 0.2 0.2 0.2` (p1M.txt).\n\n"
            + table(["date (UTC)", "packing", "spheres", "links", "threads", "order", "link gap",
                     "ns/interaction-step", "vs given", "load", "code"], body))


def dem_mpi() -> str:
    """Every record of DEM_MPI: one process at 1 thread, two ranks of 1 thread, one process at 2 threads, in turn."""
    body = []
    for r in read_jsonl(DEM_MPI):
        pack = Path(r["argv"][r["argv"].index("--pack") + 1]).name
        ranks = r.get("ranks", 1)
        mpi = (f"{r['bytes_sent_per_step_per_rank'] / 1e6:.2f}", f"{100 * r['comm_share']:.1f} %",
               f"{100 * r['ghosts_per_owned']:.1f} %") if ranks > 1 else ("–", "–", "–")
        body.append([_when(r), f"`{pack}`", n(r["spheres"]), ranks, r["threads"],
                     f"**{r['seconds_per_step']:.4f}**", f"{r['ns_per_interaction_step']:.1f}", *mpi,
                     load(r["load_average"]), r["code"]])
    return (f"### The DEM step on two MPI ranks (recorded, `benchmarks/{DEM_MPI}`)\n\n"
            "The same packing (Morton order) on one process with 1 thread, on two ranks of 1 thread "
            "(`femdem.parallel.dem`: the same numbers bit for bit), and on one process with 2 threads, in turn; "
            "best of 3 batches. MB sent: ghost rows sent per step by a rank (the rebuilds' traffic included); "
            "comm: the share of the step a rank spends in exchanges and reductions; ghosts: the spheres a rank "
            "holds for others, over those it owns. Commands: `NUMBA_NUM_THREADS=1 femdem bench dem --pack P.txt "
            "--threads 1 --steps S --repeats 3 --no-breakdown`, the same under `mpiexec -n 2`, and "
            "`NUMBA_NUM_THREADS=2 ... --threads 2` (docs/parallel.md).\n\n"
            + table(["date (UTC)", "packing", "spheres", "ranks", "threads", "s/step", "ns/interaction-step",
                     "MB sent/step/rank", "comm", "ghosts", "load", "code"], body))


def coupled_share() -> str:
    """Per case, thread count and variant, the latest record that measured that variant."""
    latest: dict[tuple, tuple[dict, dict]] = {}
    for r in read_jsonl(COUPLED_SHARE):
        if not r.get("code"):
            continue
        for variant, v in r["variants"].items():
            latest[(r["case"], r["threads"], variant)] = (r, v)
    order = ["exact", "diagonal", "relaxed", "relaxed_diagonal"]
    body = []
    for (case, threads, variant), (r, v) in sorted(
            latest.items(), key=lambda kv: (-kv[1][0]["fe_elements"], kv[0][0], kv[0][1], order.index(kv[0][2]))):
        body.append([case.split(":")[0] if case.startswith("femdem study") else case, threads, variant,
                     f"{v['step_seconds'] * 1e3:.2f}", f"{v['multiplier_seconds'] * 1e6:.0f}",
                     f"**{100 * v['multiplier_share']:.1f} %** ({100 * v['multiplier_share_median']:.1f})",
                     r["code"].split()[0], r["clock"]])
    return (f"### Coupled step: the multipliers' share (`benchmarks/{COUPLED_SHARE}`)\n\n"
            "Time per coupled step and per multiplier step (residuals, multipliers, corrections) in the fastest "
            "batch; share in the fastest batch (median in brackets); per case, threads and variant the latest "
            "record. Goal: ≤ 10 %. Command: `femdem bench coupled --case slab-study --steps 100` (and "
            "`--case slab`, `bar`, `block`, `patch`; `--threads 2` for the 2-thread rows), dates 2026-12-15.\n\n"
            + table(["case", "threads", "variant", "step ms", "multiplier µs", "share", "code", "clock"], body))


def slab_study() -> str:
    body = []
    for name, threads, date, command in SLAB_STUDIES:
        d = read_json(name)
        body.append([date, threads, d.get("substeps", 1),
                     f"{d['dem_seconds']:.0f} s ({d['spheres']['dem']:,} spheres)".replace(",", " "),
                     f"{d['coupled_seconds']:.1f} s", f"**{d['speedup']:.1f}**",
                     f"{100 * d['displacement_difference']:.2f} %",
                     f"{100 * d['impactor_velocity_difference']:.3f} %", f"`benchmarks/{name}`"])
    return ("### The slab impact, coupled against pure DEM (`femdem study slab`)\n\n"
            "Wall time of each model's step loop over the same 1.5 ms (docs/slab.md); the speedup is their ratio, "
            "the differences are the study's `displacement_difference` and `impactor_velocity_difference`. "
            "Command: `NUMBA_NUM_THREADS=T femdem study slab` (`--set substeps=auto`: the FE on its own step, "
            "docs/coupling.md §3a). Every run is listed: the spread between runs is this VM's (its pure-DEM step "
            "took 1.66 x longer on 2026-12-20 than on 2026-12-14); compare speedups, not seconds.\n\n"
            + table(["date", "threads", "FE substeps", "pure DEM", "coupled", "speedup", "displacement difference",
                     "impactor velocity difference", "summary"], body))


def adaptive_conversion() -> str:
    d = read_jsonl(ADAPTIVE_CONVERSION)[-1]
    body = []
    for r in d["runs"]:
        s = r["seconds"]
        body.append([f"{n(r['elements'])} hex8", n(r["packing_spheres"]), n(r["new_spheres"]),
                     f"{s['bridging']:.2f}", f"{s['parts']:.2f}", f"{s['coupling'] + s['factor'] + s['solver']:.2f}",
                     f"{s['transfer']:.2f}", f"**{r['total_seconds']:.1f} s**"])
    return (f"### Adaptive core: one conversion (`benchmarks/{ADAPTIVE_CONVERSION}`)\n\n"
            f"{d['case']}; fastest of two. Command: `NUMBA_NUM_THREADS=1 femdem bench coupled --case adaptive "
            "--block 12 4 --elem-size 0.01 --radius 0.0025 --batches 2` (both cube sizes), "
            f"date {str(d.get('date', '2026-12-20'))[:10]}, code {d.get('code', 'before --record')}, 1 thread, "
            "the other core busy.\n\n"
            + table(["cube", "packing spheres", "new spheres", "bridging s", "FE + DE parts s",
                     "coupling + factor + solver s", "transfer (field, links, relaxation) s", "total"], body))


def transcribed() -> str:
    """The FEM rows of 2026-12-14, measured before `--record` existed (the recorded ones are above)."""
    rows = read_jsonl(TRANSCRIBED)
    fem = [[r["mesh"], n(r["elements"]), r["threads"], f"**{r['element_ns']:g}** ({r['element_ns_median']:g})",
            f"{r['assembled_ns']:g} ({r['assembled_ns_median']:g})",
            f"{r['element_bytes_per_element']} / {r['assembled_bytes_per_element']}", load(r["load_average"]),
            f"`{r['command']}`"] for r in rows if r["bench"] == "fem"]
    return (f"### FEM step of 2026-12-14 (transcribed, `benchmarks/{TRANSCRIBED}`)\n\n"
            "ns per element-step of the hex8 explicit step, 4:1:1 box, best of 5 batches of 20 steps (median in "
            "brackets); memory held per element, element kernel / assembled block CSR. Goal ≤ 200 ns at 2 "
            "threads on ≥ 100 000 hex8. The packing, calibration and reinforcement rows transcribed with these "
            "are superseded by the recorded tables above (the file keeps them).\n\n"
            + table(["mesh", "elements", "threads", "element kernel ns", "assembled ns", "B/element", "load",
                     "command"], fem))


def _when(r: dict) -> str:
    return r["date"][:16].replace("T", " ")


def pack_recorded() -> str:
    body = [[_when(r), n(r["spheres"]), r["threads"], f"**{r['wall_seconds']:.1f} s**",
             f"{r['interior_solid_fraction']:.4f}", f"{r['fabric_anisotropy']:.4f}", load(r["load_average"]),
             r["code"], f"`{' '.join(r['argv'])}`"] for r in read_jsonl(PACK_RECORDS)]
    return (f"### Packing (recorded, `benchmarks/{PACK_RECORDS}`)\n\n"
            "`femdem.dem.packing.pack_region` of a box, timed whole (no file written). Goal ≤ 40 s for 100 000 "
            "spheres.\n\n"
            + table(["date (UTC)", "spheres", "threads", "wall", "interior solid fraction", "fabric anisotropy",
                     "load", "code", "command"], body))


def calibrate_recorded() -> str:
    body = [[_when(r), n(r["spheres"]), n(r["links"]), r["threads"], f"**{r['wall_seconds']:.0f} s**",
             f"{r['cpu_seconds']:.0f} s", r["pairs"],
             " / ".join(f"{v:+.2f}" for v in r["error_percent"].values()), load(r["load_average"]), r["code"],
             f"`{' '.join(r['argv'])}`"] for r in read_jsonl(CALIBRATE_RECORDS)]
    return (f"### Calibration (recorded, `benchmarks/{CALIBRATE_RECORDS}`)\n\n"
            "`femdem calibrate` for the built-in C30/37 targets on the default specimen: packing, static solves, "
            "tension/compression pairs. Goal ≤ 3 min for ≥ 3 000 spheres.\n\n"
            + table(["date (UTC)", "spheres", "links", "threads", "wall", "CPU", "pairs",
                     "error E / ν / f_t / f_c [%]", "load", "code", "command"], body))


def rebar_recorded() -> str:
    body = [[_when(r), n(r["segments"]), n(r["bonds"]), r["threads"], f"{1e3 * r['step_seconds']:.2f} ms",
             f"{1e3 * r['rebar_seconds']:.3f} ms", f"**{100 * r['rebar_share']:.1f} %**", load(r["load_average"]),
             r["code"], f"`{' '.join(r['argv'])}`"] for r in read_jsonl(REBAR_RECORDS)]
    return (f"### Reinforcement (recorded, `benchmarks/{REBAR_RECORDS}`)\n\n"
            "The reinforced example slab (`examples/slab_impact_rc.toml`): the bars' own work against a coupled "
            "step, medians of five alternations.\n\n"
            + table(["date (UTC)", "segments", "bonds", "threads", "coupled step", "bars", "share", "load", "code",
                     "command"], body))


def fem_recorded() -> str:
    """Every `femdem bench fem --record` line of FEM_RECORDS, in the order they ran."""
    body = []
    for r in read_jsonl(FEM_RECORDS):
        body.append([r["date"][:16].replace("T", " "), "distorted" if r["distorted"] else "structured",
                     n(r["elements"]), r["threads"],
                     f"**{r['element_ns_per_element_step']:.1f}** ({r['element_ns_per_element_step_median']:.1f})",
                     f"{r['assembled_ns_per_element_step']:.1f} ({r['assembled_ns_per_element_step_median']:.1f})",
                     f"{r['element_bytes_per_element']:.0f} / {r['assembled_bytes_per_element']:.0f}",
                     load(r["load_average"]), r["code"], f"`{' '.join(r['argv'])}`"])
    return (f"### FEM step (recorded, `benchmarks/{FEM_RECORDS}`)\n\n"
            "The same bench rerun with `--record` on 2026-12-20. The element kernel runs 2-3 x slower than in the "
            "transcribed rows of 2026-12-14 below, and so does the code of 2026-12-15 (4c2379b) on this day: "
            "alternated with it, 164 / 164 ns against this code's 162 / 126 ns (2 threads, element kernel, fresh "
            "Numba caches): the machine, not the code.\n\n"
            + table(["date (UTC)", "mesh", "elements", "threads", "element kernel ns", "assembled ns", "B/element",
                     "load", "code", "command"], body))


SECTIONS = [dem_yade, dem_scaling, dem_order, dem_mpi, slab_study, coupled_share, adaptive_conversion, fem_recorded, pack_recorded,
            calibrate_recorded, rebar_recorded, transcribed]


def render() -> str:
    head = ("<!-- generated by `python benchmarks/report.py` from the files named in each heading; "
            "edit those files or the script, not this block -->")
    return "\n\n".join([BEGIN, head, *(section() for section in SECTIONS), END])


def splice(page: str, block: str) -> str:
    if page.count(BEGIN) != 1 or page.count(END) != 1 or page.index(BEGIN) > page.index(END):
        raise SystemExit(f"report: {PAGE}: expected one {BEGIN} ... {END} block")
    return page[:page.index(BEGIN)] + block + page[page.index(END) + len(END):]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/benchmarks.md is not up to date")
    args = parser.parse_args(argv)
    page = PAGE.read_text()
    new = splice(page, render())
    if args.check:
        if new != page:
            print(f"report: {PAGE.relative_to(ROOT)} differs from the benchmark files: run "
                  "python benchmarks/report.py", file=sys.stderr)
            return 1
        return 0
    if new != page:
        tmp = PAGE.with_suffix(".md.tmp")
        tmp.write_text(new)
        tmp.replace(PAGE)
    return 0


if __name__ == "__main__":
    sys.exit(main())
