"""The ``femdem`` command line.

Every command has ``--help``. Bad input ends with one line on stderr and exit status 2 (``--debug`` shows
the traceback); outputs are written to a temporary folder and renamed into place when complete.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

from femdem import __version__
from femdem.errors import InputError, SimulationError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def parse_set(items: list[str] | None) -> dict[str, str]:
    """``--set a.b=v`` items into a dict of raw strings (each study/case converts and validates)."""
    out: dict[str, str] = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item}: expected key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        if not key:
            raise InputError(f"--set {item}: empty key")
        out[key] = value.strip()
    return out


# Top-level commands that live beside their implementation; each module has register(subparsers, add_common).
COMMAND_MODULES = [
    "femdem.dem.packing_cli",
    "femdem.materials.calibration_cli",
    "femdem.case.cli",
]


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


def _load(registry: dict[str, str], name: str):
    """The module of a registered study/bench, or None while it is not built (then it is not offered)."""
    try:
        return importlib.import_module(registry[name])
    except ModuleNotFoundError as exc:
        if exc.name != registry[name]:
            raise
        return None


def build_parser() -> argparse.ArgumentParser:
    from femdem.bench import BENCHES
    from femdem.studies import STUDIES

    parser = _Parser(prog="femdem", description="Combined finite/discrete element simulation of concrete "
                     "structures under severe impact. SI units everywhere.")
    parser.add_argument("--version", action="version", version=f"femdem {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("demo", help="the flagship case with built-in defaults",
                       description="Run the flagship case with built-in defaults into ./femdem-demo/.")
    p.add_argument("--out", default="femdem-demo", help="output folder (default ./femdem-demo)")
    _add_common(p)
    p.set_defaults(handler=_cmd_demo)

    p = sub.add_parser("study", help="a validation study", description="Run a reproducible validation study.")
    studies = p.add_subparsers(dest="study", metavar="NAME", parser_class=_Parser, required=True)
    for name in STUDIES:
        mod = _load(STUDIES, name)
        if mod is None:
            continue
        sp = studies.add_parser(name, help=mod.DESCRIPTION, description=mod.DESCRIPTION,
                                epilog=_study_options_help(mod), formatter_class=argparse.RawDescriptionHelpFormatter)
        sp.add_argument("--quick", action="store_true", help="reduced size (seconds), as used by the tests")
        sp.add_argument("--out", default=None, help=f"output folder (default ./study-{name})")
        sp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a study option")
        mod.add_arguments(sp)
        _add_common(sp)
        sp.set_defaults(handler=_cmd_study, study_module=mod)

    for module_name in COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:  # a command whose module is not built yet does not exist yet
            if exc.name != module_name:
                raise
            continue
        module.register(sub, _add_common)

    p = sub.add_parser("bench", help="performance benchmarks (one JSON line)", description="Benchmarks.")
    benches = p.add_subparsers(dest="bench", metavar="NAME", parser_class=_Parser, required=True)
    for name in BENCHES:
        mod = _load(BENCHES, name)
        if mod is None:
            continue
        bp = benches.add_parser(name, help=mod.DESCRIPTION, description=mod.DESCRIPTION)
        mod.add_arguments(bp)
        bp.add_argument("--record", metavar="FILE", default=None,
                        help="also append the JSON line, with date, code, machine and command, to FILE")
        _add_common(bp)
        bp.set_defaults(handler=_cmd_bench, bench_module=mod)
    return parser


def _study_options_help(mod) -> str | None:
    """The ``--set`` keys of a study with their defaults (full, and --quick where it differs), for its --help.

    A study declares its keys as ``FULL`` / ``QUICK`` dicts of defaults, or as ``OPTIONS``: key -> type, or key ->
    (type, full default, quick default).
    """
    full, quick = getattr(mod, "FULL", {}), getattr(mod, "QUICK", {})
    options = getattr(mod, "OPTIONS", None)
    keys = list(options) if isinstance(options, dict) else list(full)
    if not keys:
        return None
    lines = ["study options (--set KEY=VALUE; default, and with --quick where it differs):"]
    for key in keys:
        spec = options.get(key) if isinstance(options, dict) else None
        if isinstance(spec, tuple):
            f, q = spec[1], spec[2]
        elif key in full:
            f, q = full[key], quick.get(key, full[key])
        else:
            lines.append(f"  {key} ({getattr(spec, '__name__', 'value')}; default set by the study)")
            continue
        lines.append(f"  {key} = {f!r}" + (f"   (--quick: {q!r})" if q != f else ""))
    return "\n".join(lines)


def _cmd_study(args) -> int:
    from femdem.io.output import atomic_output_dir, write_summary

    out = Path(args.out or f"study-{args.study}")
    options = parse_set(args.set)
    with atomic_output_dir(out) as tmp:
        summary = args.study_module.run(tmp, quick=args.quick, options=options, args=args)
        write_summary(tmp, summary)
    headline = getattr(args.study_module, "HEADLINE", ())      # nested figures worth a line of their own
    print(json.dumps({k: v for k, v in summary.items() if not isinstance(v, (dict, list)) or k in headline},
                     default=float))
    print(f"results in {out}/ (summary.json)")
    return 0


def _cmd_bench(args) -> int:
    from femdem.bench.record import append_record, check_record_target
    from femdem.io.output import _jsonable
    from femdem.parallel.mpi import launched_rank

    check_record_target(args.record)
    result = args.bench_module.run(args)
    if result is None or launched_rank() != 0:         # a bench on several ranks reports from rank 0
        return 0
    result = _jsonable(result)
    print(json.dumps(result))
    if args.record:
        append_record(args.record, args.bench, result, args.argv)
    return 0


def _cmd_demo(args) -> int:
    from femdem.studies import demo

    return demo.run_demo(Path(args.out))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = ["femdem", *(sys.argv[1:] if argv is None else argv)]
    if not getattr(args, "handler", None):
        parser.print_help()
        return 0
    from femdem.progress import set_quiet

    set_quiet(getattr(args, "quiet", False))
    from femdem.parallel.mpi import launched_rank, one_process_only

    try:
        on_ranks = getattr(args, "mpi", False) or getattr(getattr(args, "bench_module", None), "MPI", False)
        several = not on_ranks and one_process_only(
            " ".join(args.argv[:3 if args.command in ("study", "bench") else 2]))
        if several:
            raise several
        return int(args.handler(args) or 0)
    except (InputError, SimulationError) as exc:
        if getattr(args, "debug", False):
            raise
        kind = "error" if isinstance(exc, InputError) else "simulation failed"
        if launched_rank() == 0:            # under mpiexec: one line, from rank 0
            print(f"femdem: {kind}: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, InputError) else 3
    except KeyboardInterrupt:
        print("femdem: interrupted", file=sys.stderr)
        return 130
    except BaseException:
        from femdem.parallel.mpi import abort_others

        abort_others()          # a bug on one rank of several: stop them all rather than leave them waiting
        raise


if __name__ == "__main__":
    sys.exit(main())
