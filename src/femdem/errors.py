"""Error types shared by the whole package.

`InputError` is the one exception the CLI turns into a single line on stderr and exit status 2.
Its message names what is wrong and the rule it breaks, e.g.
``--gamma = 0.8: must be >= 1``.
"""


class InputError(ValueError):
    """Bad user input (file, key, value, geometry). The message is one line, shown as is."""


class SimulationError(RuntimeError):
    """A run that became unstable (NaN, inf, runaway energy) or a kernel status flag raised."""


def require(condition: bool, message: str) -> None:
    """Raise `InputError(message)` unless `condition` holds."""
    if not condition:
        raise InputError(message)


def require_positive(name: str, value: float) -> float:
    """Return `value` as float if finite and > 0, else raise `InputError`."""
    value = float(value)
    require(value > 0.0 and value == value and value != float("inf"), f"{name} = {value:g}: must be > 0")
    return value


def millimetre_hint(mesh_size: float, length: float, ratio: float) -> str:
    """" (is the mesh in millimetres? ...)" when a mesh length is more than `ratio` times a length in metres
    beside it (a packing's, an impactor's), else "": femdem reads every length in metres."""
    return (" (is the mesh in millimetres? femdem reads every length in metres)"
            if mesh_size > ratio * length else "")
