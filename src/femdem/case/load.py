"""Read a case: TOML → ``--set`` overrides → validated `Case`, with one-line errors.

Every problem becomes an `InputError` of the form ``FILE: dotted.key = value: rule`` (``case.toml: dem.gamma =
0.8: must be ≥ 1``); a value given by ``--set`` is reported as ``--set dem.gamma=0.8: ...``.
"""

from __future__ import annotations

import difflib
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from femdem.case.schema import Case, CaseRuleError
from femdem.errors import InputError


@dataclass
class LoadedCase:
    """A validated case with where it came from."""

    case: Case
    path: Path                     # the case file
    raw: dict                      # the TOML data after overrides (as the user wrote it)
    overrides: dict[str, str] = field(default_factory=dict)

    @property
    def folder(self) -> Path:
        return self.path.parent

    def resolve_path(self, value: str) -> Path:
        """A path from the case, relative to the case file's folder."""
        p = Path(value).expanduser()
        return p if p.is_absolute() else (self.folder / p)

    def existing_file(self, key: str, value: str, what: str) -> Path:
        """`resolve_path(value)`, or InputError naming the case, the key and where it looked."""
        p = self.resolve_path(value)
        if not str(value).strip() or p.is_dir():
            raise InputError(f'{self.path}: {key} = "{value}": must name a {what}, not a folder ({p.resolve()})')
        if not p.is_file():
            raise InputError(f'{self.path}: {key} = "{value}": {what} not found ({p.resolve()})')
        return p


def read_toml(path: Path) -> dict:
    if not path.exists():
        raise InputError(f"{path}: case file not found")
    if not path.is_file():
        raise InputError(f"{path}: is not a file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc.__class__.__name__}: {exc.args[-1] if exc.args else ''})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            msg = msg[:m.start()].strip()
            raise InputError(f"{path}:{m.group(1)}: malformed TOML: {msg} (column {m.group(2)})") from None
        raise InputError(f"{path}: malformed TOML: {msg}") from None


def parse_value(text: str) -> Any:
    """A ``--set`` value as TOML (``1.5``, ``true``, ``[0, 0, 1]``, ``"a"``), else the bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides: dict[str, str]) -> dict:
    """Set ``a.b.c = value`` paths in `data` (in place); integer parts index arrays of tables."""
    for key, raw in overrides.items():
        parts = key.split(".")
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise InputError(f"--set {key}={raw}: {'.'.join(parts[:i])} has {len(node)} entries; "
                                     f"'{part}' is not an index below {len(node)}")
                part = int(part)
            elif not isinstance(node, dict):
                raise InputError(f"--set {key}={raw}: {'.'.join(parts[:i])} is a value, not a table")
            if last:
                node[part] = parse_value(raw)
            else:
                if isinstance(node, dict) and part not in node:
                    node[part] = {}
                node = node[part]
    return data


def load_case(path: str | os.PathLike, overrides: dict[str, str] | None = None) -> LoadedCase:
    """Read, override and validate a case file; raises `InputError` with one line."""
    path = Path(path)
    overrides = dict(overrides or {})
    data = apply_overrides(read_toml(path), overrides)
    try:
        case = Case.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_error(exc, data, path.name if path.name == str(path) else str(path),
                                      overrides)) from None
    return LoadedCase(case=case, path=path, raw=data, overrides=overrides)


# --- one line from a pydantic error -----------------------------------------------------------------
def _lookup(data, loc):
    node = data
    for part in loc:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return _MISSING
    return node


_MISSING = object()


def _model_at(loc) -> type[BaseModel] | None:
    """The schema model of the table at `loc` (list indices skipped)."""
    model: Any = Case
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(model, type) and issubclass(model, BaseModel)) or part not in model.model_fields:
            return None
        ann = model.model_fields[part].annotation
        model = None
        for cand in _flatten(ann):
            if isinstance(cand, type) and issubclass(cand, BaseModel):
                model = cand
                break
        if model is None:
            return None
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _flatten(ann):
    import typing

    args = typing.get_args(ann)
    if not args:
        return [ann]
    out = []
    for a in args:
        out += _flatten(a)
    return out


def fmt_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, dict):
        return "{...}"
    if isinstance(v, list):
        return "[" + ", ".join(fmt_value(x) for x in v) + "]"
    return str(v)


_TYPES = {"float_type": "must be a number", "int_type": "must be an integer", "bool_type": "must be true or false",
          "string_type": "must be a string", "list_type": "must be an array", "model_type": "must be a table",
          "dict_type": "must be a table", "finite_number": "must be a finite number",
          "int_from_float": "must be an integer", "float_parsing": "must be a number"}


def _rule(err: dict) -> str:
    t, ctx = err["type"], err.get("ctx") or {}
    if t == "greater_than_equal":
        return f"must be ≥ {ctx['ge']:g}"
    if t == "greater_than":
        return f"must be > {ctx['gt']:g}"
    if t == "less_than_equal":
        return f"must be ≤ {ctx['le']:g}"
    if t == "less_than":
        return f"must be < {ctx['lt']:g}"
    if t == "literal_error":
        return f"must be one of {ctx['expected']}"
    if t in ("too_short", "too_long"):
        return f"must have {ctx.get('min_length', ctx.get('max_length'))} entries, has {ctx.get('actual_length')}"
    if t == "missing":
        return "is missing"
    if t in _TYPES:
        return _TYPES[t]
    return err["msg"]


def format_error(exc: ValidationError, data: dict, source: str, overrides: dict[str, str]) -> str:
    """The first error of `exc` as one line naming file, dotted key, value and rule."""
    errors = exc.errors(include_url=False)
    # a structural error (unknown key, missing key) is more useful than a type error it causes elsewhere
    # and an unknown key before a missing one: a misspelt key is both, and the unknown one carries the suggestion
    err = next((e for e in errors if e["type"] == "extra_forbidden"),
               next((e for e in errors if e["type"] == "missing"), errors[0]))
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    rule_exc = (err.get("ctx") or {}).get("error")
    if isinstance(rule_exc, CaseRuleError):
        key_parts = tuple(int(p) if p.isdigit() else p for p in rule_exc.key.split("."))
        full = loc + key_parts if not rule_exc.key.startswith(("supports.",)) or loc else key_parts
        value = _lookup(data, full)
        return _line(source, full, value if value is not _MISSING else rule_exc.value, rule_exc.rule, overrides)
    if err["type"] == "extra_forbidden":
        model = _model_at(loc[:-1])
        known = list(model.model_fields) if model else []
        hint = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.6)
        what = "section" if len(loc) == 1 else "key"
        rule = f"unknown {what}" + (f" (did you mean `{hint[0]}`?)" if hint else
                                    (f"; known: {', '.join(known)}" if known else ""))
        return _line(source, loc, _MISSING, rule, overrides)
    value = _lookup(data, loc)
    return _line(source, loc, value, _rule(err), overrides)


def _dotted(loc) -> str:
    return ".".join(str(p) for p in loc)


def _line(source, loc, value, rule, overrides) -> str:
    key = _dotted(loc)
    shown = "" if value is _MISSING or value is None else f" = {fmt_value(value)}"
    over = next((k for k in overrides if key == k or key.startswith(k + ".") or k.startswith(key + ".")), None)
    if over == key:
        return f"--set {over}={overrides[over]}: {rule}"
    if over is not None:
        return f"--set {over}={overrides[over]}: {key}{shown}: {rule}"
    return f"{source}: {key}{shown}: {rule}"
