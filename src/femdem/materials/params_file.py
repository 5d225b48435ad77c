"""PARAMS.toml: the DEM micro parameters written by ``femdem calibrate`` and read by studies and cases.

Layout (SI units; angles in degrees, as engineers quote them)::

    [dem]
    young_de = 5.1e10                # E_DE, contact modulus [Pa]
    stiffness_ratio = 0.21           # alpha = K_s/K_n [-]
    tensile_strength = 4.2e6         # t [Pa]
    cohesion = 4.1e7                 # C_0 [Pa]
    friction_angle_deg = 30.0        # phi_i [deg]
    contact_friction_angle_deg = 30.0
    softening = 5.0                  # zeta [-]
    gamma = 1.5                      # interaction range [-]
    rolling_stiffness = 0.2          # beta_r of the moment transfer [-] (0: free rotations)
    surface_factor = 1.0             # c of the free-surface layer's links [-] (1: off; femdem.dem.surface)
    rate_dependence = "off"          # "mc2010" or "mc2010-low": strengths grow with the links' strain rate
    shear_softening = 5.0            # zeta_s of the cohesion's softening [-] (absent: zeta_s = zeta)
    moment_limit = true              # the moment transfer bounded by the bond section's strength (absent: false)
    density = 2400.0                 # concrete density [kg/m^3] (the DE density follows from the packing)

    [calibration]                    # informational: targets and achieved values
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from pathlib import Path

from femdem.dem.laws.hentz import HentzParams
from femdem.errors import InputError

DEM_KEYS = {
    "young_de": float, "stiffness_ratio": float, "tensile_strength": float, "cohesion": float,
    "friction_angle_deg": float, "contact_friction_angle_deg": float, "softening": float, "gamma": float,
    "rolling_stiffness": float, "surface_factor": float, "density": float, "rate_dependence": str,
    "shear_softening": float, "moment_limit": bool,
}
REQUIRED = ("young_de", "stiffness_ratio", "tensile_strength", "cohesion")


def params_to_dict(params: HentzParams, density: float) -> dict:
    return {
        "young_de": params.young_de, "stiffness_ratio": params.stiffness_ratio,
        "tensile_strength": params.tensile_strength, "cohesion": params.cohesion,
        "friction_angle_deg": round(math.degrees(params.friction_angle), 12),
        "contact_friction_angle_deg": round(math.degrees(params.contact_friction_angle), 12),
        "softening": params.softening, "gamma": params.gamma, "rolling_stiffness": params.rolling_stiffness,
        "surface_factor": params.surface_factor, "rate_dependence": params.rate_dependence, "density": density,
        **({} if params.shear_softening is None else {"shear_softening": params.shear_softening}),
        **({"moment_limit": True} if params.moment_limit else {}),
    }


def params_from_dict(d: dict, source: str = "params") -> tuple[HentzParams, float]:
    """HentzParams and concrete density from a ``[dem]`` table; one-line `InputError` on bad keys/values."""
    for key, value in d.items():
        if key not in DEM_KEYS:
            hint = difflib.get_close_matches(key, DEM_KEYS, n=1)
            raise InputError(f"{source}: unknown key dem.{key}" + (f" (did you mean '{hint[0]}'?)" if hint else ""))
        if DEM_KEYS[key] is str:
            if not isinstance(value, str):
                raise InputError(f"{source}: dem.{key} = {value!r}: must be a string")
        elif DEM_KEYS[key] is bool:
            if not isinstance(value, bool):
                raise InputError(f"{source}: dem.{key} = {value!r}: must be true or false")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{source}: dem.{key} = {value!r}: must be a number")
    for key in REQUIRED:
        if key not in d:
            raise InputError(f"{source}: dem.{key} is missing")
    kwargs = {k: float(d[k]) for k in ("young_de", "stiffness_ratio", "tensile_strength", "cohesion") }
    for k in ("softening", "gamma", "rolling_stiffness", "surface_factor", "shear_softening"):
        if k in d:
            kwargs[k] = float(d[k])
    for k in ("rate_dependence", "moment_limit"):
        if k in d:
            kwargs[k] = d[k]
    for k in ("friction_angle", "contact_friction_angle"):
        if f"{k}_deg" in d:
            kwargs[k] = math.radians(float(d[f"{k}_deg"]))
    density = float(d.get("density", 2400.0))
    if not density > 0:
        raise InputError(f"{source}: dem.density = {density:g}: must be > 0")
    try:
        params = HentzParams(**kwargs)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    return params, density


def read_params(path: str | os.PathLike) -> tuple[HentzParams, float]:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: parameter file not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: malformed TOML ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc.__class__.__name__})") from None
    if "dem" not in data or not isinstance(data["dem"], dict):
        raise InputError(f"{path}: no [dem] table")
    return params_from_dict(data["dem"], source=str(path))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def write_params(path: str | os.PathLike, params: HentzParams, density: float, calibration: dict | None = None,
                 comment: str = "") -> None:
    """Write PARAMS.toml atomically (temporary file, then rename)."""
    path = Path(path)
    lines = [f"# {line}" for line in comment.splitlines()] + ["[dem]"]
    for k, v in params_to_dict(params, density).items():
        lines.append(f"{k} = {_toml_value(v)}")
    if calibration:
        lines += ["", "[calibration]"]
        for k, v in calibration.items():
            lines.append(f"{k} = {_toml_value(v)}")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)
