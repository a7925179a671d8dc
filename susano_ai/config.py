"""One typed, immutable configuration tree, loaded from TOML profiles and validated at start.

Profiles are merged in order (later files override earlier ones), then ``--set KEY=VALUE``
overrides are applied, then the merged tables are turned into frozen dataclasses. Every problem
(unknown key, wrong type, value out of range, missing required key) raises :class:`ConfigError`
with one line naming the key and the file it came from.

Each section is a frozen dataclass in ``susano_ai.settings``; a field's range is declared with
:func:`settings.rng` in its metadata. Each part of the program receives only its own section.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import math
import os
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

from .field import FieldGeometry
from .settings import (
    ControlSettings,
    FieldSettings,
    GoalSettings,
    LogSettings,
    MatchSettings,
    PlannerSettings,
    PlaySettings,
    RadioSettings,
    RecordingSettings,
    RefereeSettings,
    RobotSettings,
    RulesSettings,
    SafetySettings,
    SimSettings,
    TeamSettings,
    TickSettings,
    TrackerSettings,
    VisionSettings,
)
from .tick.goals import FORMATION_KEYS


def _shipped_folder(package: str) -> Path:
    """The folder of a data package shipped with susano-ai (installed as files, never zipped)."""
    folder = resources.files(package)
    if not isinstance(folder, Path):
        raise RuntimeError(f"{package}: susano-ai must be installed as files, not zipped")
    return folder


# The repository's config/, installed as the package susano_ai.profiles (see pyproject.toml).
CONFIG_DIR = _shipped_folder("susano_ai.profiles")
FIELDS_DIR = CONFIG_DIR / "fields"
DEFAULT_PROFILE = CONFIG_DIR / "default.toml"


class ConfigError(ValueError):
    """A configuration problem, with the key and the file it came from in its message."""


@dataclass(frozen=True)
class Config:
    """The whole configuration. ``geometry`` is the field profile named by ``field.profile``."""

    team: TeamSettings
    field: FieldSettings
    vision: VisionSettings
    referee: RefereeSettings
    tracker: TrackerSettings
    planner: PlannerSettings
    robot: RobotSettings
    radio: RadioSettings
    tick: TickSettings
    safety: SafetySettings
    rules: RulesSettings
    goals: GoalSettings
    play: PlaySettings
    control: ControlSettings
    recording: RecordingSettings
    sim: SimSettings
    log: LogSettings
    match: MatchSettings
    geometry: FieldGeometry
    sources: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The configuration as plain data (for storing in a recording)."""
        out = _to_plain(self)
        assert isinstance(out, dict)
        return out


def _to_plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple | list):
        return [_to_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if isinstance(value, Path):
        return str(value)
    return value


# ---------------------------------------------------------------------------------------------
# Loading and merging


# How a match plays by the crash rule, as config/match.toml has it (sim --match and bench match
# put these on top of their profile): the paper mode brakes for opponents closing in, within
# 1200 mm (at 600 mm a supporter at 2.7 m/s met an opponent at 2.0 m/s before it could brake: a
# drawn crash; bench match: at-fault crashes 7 -> 4, docs/play.md).
MATCH_PLANNER = ("planner.paper_crash_cap=true", "planner.crash_range=1200.0")


def load_config(
    paths: Sequence[str | Path] = (),
    overrides: Sequence[str] = (),
    *,
    base: Path | None = DEFAULT_PROFILE,
) -> Config:
    """Load ``base`` (the defaults profile), then ``paths`` in order, then ``overrides``.

    Each of ``paths`` is a shipped profile by name (``"sim"``) or a file (see :func:`profile_path`).
    """
    merged: dict[str, Any] = {}
    origin: dict[str, str] = {}
    files = ([base] if base is not None else []) + [profile_path(p) for p in paths]
    for path in files:
        _merge(merged, origin, _read_profile(path), str(path), "")
    for item in overrides:
        key, value = _parse_override(item)
        _merge(merged, origin, _nest(key, value), f"--set {item}", "")
    built = _build_sections(merged, origin)
    field_settings: FieldSettings = built["field"]
    geometry = load_field_profile(field_settings.profile, origin.get("field.profile", "defaults"))
    cfg = Config(**built, geometry=geometry, sources=tuple(str(p) for p in files))
    validate(cfg, origin)
    return cfg


def config_from_dict(data: Mapping[str, Any], source: str = "recording") -> Config:
    """Rebuild a Config from :meth:`Config.to_dict` output (e.g. the copy stored in a recording),
    validated like a file; the field geometry comes from the data, not from config/fields/."""
    tables = dict(data)
    geometry_data = tables.pop("geometry", None)
    sources = tables.pop("sources", [])
    origin = {key: source for key in tables}
    built = _build_sections(tables, origin)
    if not isinstance(geometry_data, dict):
        raise ConfigError(f"{source}: the stored configuration has no field geometry")
    geometry = _build(FieldGeometry, geometry_data, "geometry", {"geometry": source})
    return Config(**built, geometry=geometry, sources=tuple(str(s) for s in sources))


def _build_sections(merged: Mapping[str, Any], origin: Mapping[str, str]) -> dict[str, Any]:
    tables = {f.name for f in dataclasses.fields(Config)} - {"geometry", "sources"}
    for key in merged:
        if key not in tables:
            raise ConfigError(f"{origin.get(key, '?')}: unknown section or key '{key}'")
    hints = get_type_hints(Config)
    return {
        name: _build(hints[name], merged.get(name, {}), name, origin) for name in sorted(tables)
    }


def is_shipped_name(value: str | Path) -> bool:
    """A bare name (no folder, no ``.toml``) names a file shipped with susano-ai; anything else
    is a path, relative to the current folder."""
    if isinstance(value, Path):
        return False
    return not value.endswith(".toml") and "/" not in value and os.sep not in value


def profile_path(value: str | Path) -> Path:
    """A ``--config`` value: a shipped profile by name (``sim`` is config/sim.toml, found in the
    installed package), or the path of a TOML file, relative to the current folder."""
    if not is_shipped_name(value):
        return Path(value)
    path = CONFIG_DIR / f"{value}.toml"
    if not path.is_file():
        raise ConfigError(
            f"profile '{value}': no such shipped profile (shipped: {', '.join(profile_names())};"
            " a file of your own is a path ending in .toml)"
        )
    return path


def profile_names() -> list[str]:
    """The profiles shipped with susano-ai, by name."""
    return sorted(p.stem for p in CONFIG_DIR.glob("*.toml"))


def load_field_profile(name: str, where: str = "field.profile") -> FieldGeometry:
    """Read a shipped field profile by name (config/fields/NAME.toml in the package), or a path
    to a TOML file (relative to the current folder), into a FieldGeometry."""
    path = FIELDS_DIR / f"{name}.toml" if is_shipped_name(name) else Path(name)
    if not path.is_file():
        known = ", ".join(field_profile_names())
        raise ConfigError(f"{where}: field.profile: no field profile '{name}' (known: {known})")
    data = _read_toml(path)
    data.setdefault("name", path.stem)
    origin = {f"field.{k}": str(path) for k in data}
    geometry = _build(FieldGeometry, data, "field", origin)
    assert isinstance(geometry, FieldGeometry)
    return geometry


def field_profile_names() -> list[str]:
    return sorted(p.stem for p in FIELDS_DIR.glob("*.toml"))


def _read_profile(path: Path) -> dict[str, Any]:
    if not path.is_absolute() and not path.exists():
        raise ConfigError(
            f"{path}: no such config file in {Path.cwd()} (shipped profiles are named without"
            f" folder or .toml: {', '.join(profile_names())})"
        )
    return _read_toml(path)


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line});"
            " TOML files are UTF-8"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def _merge(
    into: dict[str, Any], origin: dict[str, str], new: Mapping[str, Any], src: str, prefix: str
) -> None:
    for key, value in new.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], origin, value, src, dotted + ".")
        else:
            into[key] = value
        origin[dotted] = src
        if isinstance(value, dict):
            _mark(origin, value, src, dotted + ".")


def _mark(origin: dict[str, str], table: Mapping[str, Any], src: str, prefix: str) -> None:
    for key, value in table.items():
        origin[f"{prefix}{key}"] = src
        if isinstance(value, dict):
            _mark(origin, value, src, f"{prefix}{key}.")


def _parse_override(item: str) -> tuple[str, Any]:
    key, sep, raw = item.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(
            f"--set {item}: expected KEY=VALUE with a dotted key, e.g. vision.port=10020"
        )
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word: take it as a string (team.color=blue)
    return key, value


def _nest(key: str, value: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    cur = out
    parts = key.split(".")
    for part in parts[:-1]:
        cur[part] = {}
        cur = cur[part]
    cur[parts[-1]] = value
    return out


# ---------------------------------------------------------------------------------------------
# Building typed values

T = TypeVar("T")


def _build(tp: Any, value: Any, key: str, origin: Mapping[str, str]) -> Any:
    where = origin.get(key, "defaults")
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: {key}: expected a table, got {_show(value)}")
        return _build_dataclass(tp, value, key, origin)
    return _convert(tp, value, key, where)


def _build_dataclass(cls: Any, table: dict[str, Any], key: str, origin: Mapping[str, str]) -> Any:
    hints = get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for name in table:
        if name not in names:
            sub = f"{key}.{name}"
            known = ", ".join(sorted(names))
            raise ConfigError(f"{origin.get(sub, '?')}: unknown key '{sub}' (known: {known})")
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        sub = f"{key}.{f.name}"
        if f.name in table:
            val = _build(hints[f.name], table[f.name], sub, origin)
            _check_range(f, val, sub, origin.get(sub, "defaults"))
            kwargs[f.name] = val
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            if dataclasses.is_dataclass(hints[f.name]):
                kwargs[f.name] = _build(hints[f.name], {}, sub, origin)
            else:
                raise ConfigError(
                    f"{origin.get(key, 'config')}: missing key '{sub}' "
                    f"(set it in a profile or with --set {sub}=...)"
                )
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:  # cross-field checks in __post_init__
        raise ConfigError(f"{origin.get(key, 'config')}: {key}: {exc}") from None


def _convert(tp: Any, value: Any, key: str, where: str) -> Any:
    origin_tp = get_origin(tp)
    if tp is Any:
        return value
    if origin_tp is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            options = ", ".join(repr(a) for a in allowed)
            raise ConfigError(f"{where}: {key}: expected one of {options}, got {_show(value)}")
        return value
    if origin_tp in (types.UnionType, typing.Union):
        args = get_args(tp)
        if type(None) in args and (value is None or value == ""):
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, key, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: {key}: bad value {_show(value)}")
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: {key}: expected true or false, got {_show(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: {key}: expected an integer, got {_show(value)}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: {key}: expected a number, got {_show(value)}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: {key}: expected a finite number, got {_show(value)}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: {key}: expected a string, got {_show(value)}")
        return value
    if tp is Path:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: {key}: expected a path string, got {_show(value)}")
        return Path(value)
    if origin_tp is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: {key}: expected an array, got {_show(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{key}[{i}]", where) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(
                f"{where}: {key}: expected an array of {len(args)} values, got {len(value)}"
            )
        pairs = enumerate(zip(args, value, strict=True))
        return tuple(_convert(a, v, f"{key}[{i}]", where) for i, (a, v) in pairs)
    if origin_tp is dict:
        ktp, vtp = get_args(tp)
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: {key}: expected a table, got {_show(value)}")
        return {
            _convert(ktp, k, key, where): _convert(vtp, v, f"{key}.{k}", where)
            for k, v in value.items()
        }
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: {key}: expected a table, got {_show(value)}")
        return _build_dataclass(tp, value, key, {})
    raise ConfigError(f"{where}: {key}: unsupported setting type {tp!r}")  # a programming error


def _check_range(f: dataclasses.Field[Any], value: Any, key: str, where: str) -> None:
    lo = f.metadata.get("min")
    hi = f.metadata.get("max")
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if not isinstance(v, int | float) or isinstance(v, bool):
            continue
        if lo is not None and v < lo:
            raise ConfigError(f"{where}: {key}: {v} is below the minimum {lo}")
        if hi is not None and v > hi:
            raise ConfigError(f"{where}: {key}: {v} is above the maximum {hi}")


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# ---------------------------------------------------------------------------------------------
# Checks across keys (after the types and ranges), each naming the key and its file


def validate(cfg: Config, origin: Mapping[str, str]) -> None:
    """What no single field can check: addresses (the syntax; that the interface is this
    machine's is checked at start, :mod:`susano_ai.service.preflight`), duplicate robot ids, the
    formations' keys and spots. Raises :class:`ConfigError` naming the key and its file."""

    def where(key: str) -> str:
        return origin.get(key, "defaults")

    for section in ("vision", "referee"):
        settings = getattr(cfg, section)
        _check_group(f"{section}.group", settings.group, where(f"{section}.group"))
        key = f"{section}.interface"
        _check_address(key, settings.interface, where(key))
    _check_no_duplicates("team.robot_ids", cfg.team.robot_ids, where("team.robot_ids"))
    for state, spots in cfg.goals.formations.items():
        key = f"goals.formations.{state}"
        if state not in FORMATION_KEYS:
            raise ConfigError(
                f"{where(key)}: unknown key '{key}' (known: {', '.join(FORMATION_KEYS)})"
            )
        _check_no_duplicates(key, spots, where(key), "spot", "two robots would share it")


def _check_group(key: str, value: str, where: str) -> None:
    _check_address(key, value, where)
    if not ipaddress.IPv4Address(value).is_multicast:
        raise ConfigError(
            f"{where}: {key}: '{value}' is not a multicast group (224.0.0.0 to 239.255.255.255)"
        )


def _check_address(key: str, value: str, where: str) -> None:
    try:
        ipaddress.IPv4Address(value)
    except ValueError:
        raise ConfigError(
            f"{where}: {key}: '{value}' is not an IPv4 address (four numbers 0-255: a.b.c.d)"
        ) from None


def _check_no_duplicates(
    key: str, values: Sequence[Any], where: str, what: str = "robot id", why: str = ""
) -> None:
    seen: set[Any] = set()
    for i, value in enumerate(values):
        if value in seen:
            first = list(values).index(value)
            shown = list(value) if isinstance(value, tuple) else value
            because = f": {why}" if why else ""
            raise ConfigError(
                f"{where}: {key}: {what} {shown} is given twice (at {first} and {i}){because}"
            )
        seen.add(value)


def with_overrides(cfg: Config, overrides: Sequence[str], source: str = "stored config") -> Config:
    """``cfg`` with ``--set`` style overrides applied and validated (e.g. on a recording's config).
    Changing ``field.profile`` reloads the geometry from that profile."""
    data = cfg.to_dict()
    profile_changed = False
    for item in overrides:
        key, value = _parse_override(item)
        table = data
        parts = key.split(".")
        for part in parts[:-1]:
            nxt = table.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {item}: '{part}' is not a section")
            table = nxt
        table[parts[-1]] = value
        profile_changed |= key == "field.profile"
    new = config_from_dict(data, source)
    if profile_changed:
        geometry = load_field_profile(new.field.profile, "--set field.profile")
        new = dataclasses.replace(new, geometry=geometry)
    return new
