"""The configuration reference, generated from ``susano_ai/settings.py`` itself.

Every section class, every field with its type, default, range and the comment lines written
above it in the source. ``docs/configuration.md`` is this module's output (a test checks it is
fresh: regenerate with ``susano-ai config --doc > docs/configuration.md``), so the reference
cannot drift from the code. ``to_toml`` prints an effective configuration as TOML.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
import math
import typing
from pathlib import Path
from typing import Any

from . import settings as settings_module
from .config import Config

_INTRO = """\
# Configuration reference

Generated from `susano_ai/settings.py` by `susano-ai config --doc`; do not edit by hand.

A configuration is TOML. Profiles load in order: `default` first, then each `--config NAME|PATH`
(later ones override earlier ones), then each `--set KEY=VALUE` (values are TOML:
`--set vision.port=10020`, `--set team.color=yellow`, `--set 'team.robot_ids=[1, 2]'`). Every key
is checked at start: an unknown key, a wrong type or a value out of range stops the program with
one line that names the key and the file. `susano-ai config --config sim` prints the
configuration that results.

A bare name (`--config sim`, `field.profile = "div-b-2026"`, `--scenario paper-fig13`) is a file
shipped with susano-ai: the repository's `config/`, installed inside the package, so it is found
from any folder, from a checkout or a wheel. Anything with a folder or ending in `.toml` is a path,
relative to the current folder (`--config my-match.toml`, `--scenario path/to/mine.toml`); so are
`recording.dir` and the files given to `replay` and `plot`. An unknown name lists the shipped
ones. Shipped profiles: `default` (always loaded first), `match` (a venue: real SSL-Vision, game
controller and USB XBee), `sim` (everything on loopback for the embedded simulator),
`sim-slippery` (an overlay for a slippery field); field geometries `config/fields/`:
`div-a-2026`, `div-b-2026`, `div-a-2019`; scenarios `config/scenarios/` (benchmark and simulator
scenarios, see docs/planner.md). `susano-ai config --config match > my-match.toml` writes a
complete profile (every key) to edit.
"""


def render_doc() -> str:
    """The Markdown reference of every configuration key."""
    source = inspect.getsource(settings_module)
    tree = ast.parse(source)
    lines = source.splitlines()
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    out = [_INTRO]
    for f in dataclasses.fields(Config):
        if f.name in ("geometry", "sources"):
            continue
        cls = _section_class(f.name)
        node = classes[cls.__name__]
        hints = typing.get_type_hints(cls)
        out.append(f"\n## [{f.name}]\n")
        doc = cls.__dict__.get("__doc__") or ""
        if doc and not doc.startswith(f"{cls.__name__}("):  # not dataclass's generated one
            out.append(" ".join(doc.split()) + "\n")
        out.append("| key | type | default | range | meaning |")
        out.append("|---|---|---|---|---|")
        for stmt in node.body:
            if not isinstance(stmt, ast.AnnAssign) or not isinstance(stmt.target, ast.Name):
                continue
            name = stmt.target.id
            field = next(x for x in dataclasses.fields(cls) if x.name == name)
            out.append(
                f"| `{f.name}.{name}` | {_type(hints[name], stmt, source)} | {_default(field)} | "
                f"{_range(field)} | {_comment(lines, stmt.lineno)} |"
            )
    return "\n".join(out) + "\n"


def _section_class(name: str) -> Any:
    hint = {f.name: f.type for f in dataclasses.fields(Config)}[name]
    cls = getattr(settings_module, str(hint))
    return cls


def _type(hint: Any, stmt: ast.AnnAssign, source: str) -> str:
    if typing.get_origin(hint) is typing.Literal:
        return " or ".join(f"`{json.dumps(v)}`" for v in typing.get_args(hint))
    text = ast.get_source_segment(source, stmt.annotation) or "?"
    return f"`{text}`".replace("|", "\\|")


def _default(field: dataclasses.Field[Any]) -> str:
    if field.default is not dataclasses.MISSING:
        value: Any = field.default
    elif field.default_factory is not dataclasses.MISSING:
        value = field.default_factory()
    else:
        return "**required**"
    return f"`{_toml_value(value)}`".replace("|", "\\|")


def _range(field: dataclasses.Field[Any]) -> str:
    lo, hi = field.metadata.get("min"), field.metadata.get("max")
    if lo is None and hi is None:
        return ""
    return f"{_num(lo) if lo is not None else ''} .. {_num(hi) if hi is not None else ''}"


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(v)


def _comment(lines: list[str], lineno: int) -> str:
    """The comment block above line ``lineno`` (1-based): directly above it, or above the run of
    fields it belongs to (one comment may describe several consecutive fields)."""
    i = lineno - 2
    while i >= 0 and _is_field(lines[i]):
        i -= 1
    parts: list[str] = []
    while i >= 0 and lines[i].strip().startswith("#"):
        parts.insert(0, lines[i].strip().lstrip("#").strip())
        i -= 1
    return " ".join(parts).replace("|", "\\|")


def _is_field(line: str) -> bool:
    text = line.strip()
    return bool(text) and not text.startswith(("#", '"', "class ", "@")) and ":" in text


# ---------------------------------------------------------------------------------------------


def to_toml(cfg: Config) -> str:
    """An effective configuration as TOML (the field geometry as a comment)."""
    data = cfg.to_dict()
    geometry = data.pop("geometry")
    sources = data.pop("sources")
    out = [f"# loaded from: {', '.join(sources) or '(defaults)'}"]
    out.append(f"# field geometry: {json.dumps(geometry)}")
    for section, table in data.items():
        _table(out, section, table)
    return "\n".join(out) + "\n"


def _table(out: list[str], name: str, table: dict[str, Any]) -> None:
    out.append(f"\n[{name}]")
    nested = []
    for key, value in table.items():
        if isinstance(value, dict):
            nested.append((key, value))
        else:
            out.append(f"{key} = {_toml_value(value)}")
    for key, value in nested:
        _table(out, f"{name}.{key}", value)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str | Path):
        return json.dumps(str(value))
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    return json.dumps(str(value))
