"""What the studies that reproduce a published impact test share (`femdem study penetration`, `dropweight`): the
concrete's options and its calibration on the source's material data alone."""

from __future__ import annotations

from pathlib import Path

from femdem.errors import InputError

RATE_LAWS = ("off", "mc2010", "mc2010-low")


def check_concrete_options(out: dict) -> dict:
    """The ``rate_dependence`` and ``params`` options (`out` changed in place: ``params`` made absolute and read,
    so a bad file is refused before any run); one-line `InputError` otherwise."""
    if out["rate_dependence"] not in RATE_LAWS:
        raise InputError(f"--set rate_dependence={out['rate_dependence']}: must be off, mc2010 or mc2010-low")
    if out["params"]:
        from femdem.materials.params_file import read_params

        path = Path(out["params"]).expanduser().resolve()
        read_params(path)
        out["params"] = str(path)
    return out


def calibrate_concrete(path: Path, *, young: float, tensile: float, compressive: float, density: float,
                       opts: dict, what: str, softening: float | None = None) -> str:
    """`femdem calibrate` on E, f_t, f_c, nu = 0.2 and `density` (undamped, the options' intact-link friction
    angle, rate law and ``moment_limit``, `softening` zeta if given, ``--quick`` with ``quick_calibration``),
    written to `path` (``NAME_moment_limit.toml`` with the bound) unless it exists; returns its path. `what` names
    the concrete in the messages."""
    from femdem.materials import calibration_cli

    if opts.get("moment_limit"):
        path = path.with_name(f"{path.stem}_moment_limit{path.suffix}")
    if path.exists():
        return str(path)
    argv = ["--young", repr(young), "--poisson", "0.2", "--tensile-strength", repr(tensile),
            "--compressive-strength", repr(compressive), "--density", repr(density), "--friction-angle",
            repr(opts["friction_angle"]), "--damping", "0", "--rate-dependence", opts["rate_dependence"]]
    if softening is not None:
        argv += ["--softening", repr(softening)]
    if opts.get("moment_limit"):
        argv += ["--moment-limit"]
    argv += ["--out", str(path)] + (["--quick"] if opts["quick_calibration"] else [])
    print(f"calibrating the DEM on {what}")
    if calibration_cli.main(argv) != 0:
        raise InputError(f"the calibration on {what} failed (femdem calibrate {' '.join(argv)})")
    return str(path)
