"""Locating packaged files (DBCs, profiles, vehicles, fixtures) by name or path.

Everything goes through ``importlib.resources`` so that editable and regular
(wheel) installs find the same files.
"""

from importlib import resources
from pathlib import Path

from .errors import ConfigError, DbcError


def data_dir(kind: str) -> Path:
    """Directory of a packaged data kind: 'dbc', 'fixtures', 'vss', 'profiles', 'vehicles', 'models', 'scenarios'."""
    if kind in ("dbc", "fixtures", "vss"):
        root = resources.files(f"mufric_ecu.data.{kind}")
    elif kind in ("profiles", "vehicles"):
        root = resources.files("mufric_ecu.config") / kind
    elif kind == "models":
        root = resources.files("mufric_ecu.models")
    elif kind == "scenarios":
        root = resources.files("mufric_ecu.sim") / "scenarios"
    else:
        raise ValueError(f"unknown data kind {kind!r}")
    return Path(str(root))


def list_names(kind: str, suffix: str = ".yaml") -> list[str]:
    return sorted(p.name[: -len(suffix)] for p in data_dir(kind).iterdir() if p.name.endswith(suffix))


def resolve(kind: str, name_or_path: str | Path, suffix: str = ".yaml") -> Path:
    """A shipped file selected by name (e.g. ``native``) or any file by path."""
    p = Path(name_or_path)
    if p.suffix or p.parent != Path("."):
        if not p.is_file():
            raise ConfigError(f"{p}: no such file")
        return p
    candidate = data_dir(kind) / f"{name_or_path}{suffix}"
    if candidate.is_file():
        return candidate
    names = ", ".join(list_names(kind, suffix)) or "none"
    raise ConfigError(f"unknown {kind[:-1] if kind.endswith('s') else kind} {name_or_path!r} (shipped: {names})")


def dbc_path(name: str | Path, relative_to: Path | None = None) -> Path:
    """A DBC file by bare file name (from the packaged dbc/ folder), or a path."""
    p = Path(name)
    if p.is_absolute() and p.is_file():
        return p
    if relative_to is not None and (relative_to / p).is_file():
        return relative_to / p
    packaged = data_dir("dbc") / p.name
    if p.parent == Path(".") and packaged.is_file():
        return packaged
    if p.is_file():
        return p
    raise DbcError(f"DBC file {str(name)!r} not found (looked in {data_dir('dbc')})")
