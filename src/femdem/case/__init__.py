"""Case files: the TOML schema (`schema`), reading with one-line errors (`load`), the builder case → parts
(`builder`), the resolved case (`resolved`) and the generated reference (`reference`)."""

from femdem.case.load import LoadedCase, load_case
from femdem.case.schema import Case

__all__ = ["Case", "LoadedCase", "load_case"]
