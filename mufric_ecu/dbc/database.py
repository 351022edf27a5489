"""Loading DBC files with cantools, with errors that name the file."""

from functools import lru_cache
from pathlib import Path

import cantools

from ..errors import DbcError
from ..resources import dbc_path


@lru_cache(maxsize=16)
def _load(path: str, strict: bool):
    try:
        # cp1252 is the DBC default (abs.dbc carries cp1252 degree signs).
        return cantools.database.load_file(path, database_format="dbc", encoding="cp1252", strict=strict)
    except FileNotFoundError as exc:
        raise DbcError(f"{path}: no such DBC file") from exc
    except Exception as exc:  # cantools raises several parser-specific types
        raise DbcError(f"{path}: cannot load DBC: {exc}") from exc


def load_dbc(name_or_path: str | Path, strict: bool = True, relative_to: Path | None = None):
    """A cantools Database; ``name_or_path`` is a packaged file name (``mufric.dbc``) or a path.

    Big production DBCs need ``strict=False`` (overlapping or out-of-range definitions).
    """
    return _load(str(dbc_path(name_or_path, relative_to).resolve()), strict)


def native_dbc():
    return load_dbc("mufric.dbc")


def get_message(db, name_or_id, source: str = "DBC"):
    try:
        if isinstance(name_or_id, int):
            return db.get_message_by_frame_id(name_or_id)
        return db.get_message_by_name(name_or_id)
    except KeyError:
        label = hex(name_or_id) if isinstance(name_or_id, int) else repr(name_or_id)
        raise DbcError(f"{source}: no message {label}") from None


def get_signal(message, name: str, source: str = "DBC"):
    for s in message.signals:
        if s.name == name:
            return s
    raise DbcError(f"{source}: message {message.name!r} has no signal {name!r}")
