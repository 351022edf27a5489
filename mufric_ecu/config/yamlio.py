"""YAML loading that keeps line numbers, so every error names file, line and key."""

from pathlib import Path

import yaml

from ..errors import ConfigError


class LineDict(dict):
    """A mapping from YAML with ``lines[key]`` = 1-based line of the key."""

    lines: dict
    line: int | None  # of the mapping itself (set by the loader; absent on a LineDict made in code)
    source: str = "?"

    def where(self, key=None) -> str:
        line = self.lines.get(key) if key is not None else getattr(self, "line", None)
        return f"{self.source}:{line}" if line else self.source


class _Loader(yaml.SafeLoader):
    pass


def _construct_mapping(loader, node):
    loader.flatten_mapping(node)
    out = LineDict()
    out.lines = {}
    out.line = node.start_mark.line + 1
    out.source = loader.name
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if isinstance(key, (dict, list)):  # YAML's "? " complex keys: no configuration key is one
            raise ConfigError(f"{loader.name}:{key_node.start_mark.line + 1}: a key must be a name, not a "
                              f"{'mapping' if isinstance(key, dict) else 'list'}")
        if key in out:
            raise ConfigError(f"{loader.name}:{key_node.start_mark.line + 1}: duplicate key {key!r}")
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_yaml(path: Path) -> LineDict:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    try:
        loader = _Loader(text)  # the reader refuses control characters already here
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML: {str(exc).splitlines()[0]}") from None
    loader.name = str(path)
    try:
        data = loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f":{mark.line + 1}" if mark else ""
        raise ConfigError(f"{path}{line}: invalid YAML: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML: {str(exc).splitlines()[0]}") from None
    finally:
        loader.dispose()
    if not isinstance(data, LineDict):
        raise ConfigError(f"{path}: expected a mapping at top level")
    return data


def check_keys(d: LineDict, allowed, required=(), what="section"):
    for k in d:
        if k not in allowed:
            raise ConfigError(f"{d.where(k)}: unknown key {k!r} in {what} (allowed: {', '.join(sorted(allowed))})")
    for k in required:
        if k not in d:
            raise ConfigError(f"{d.where()}: {what} is missing required key {k!r}")


def number(d: LineDict, key, lo=None, hi=None, default=None, integer=False):
    if key not in d:
        if default is None:
            raise ConfigError(f"{d.where()}: missing required key {key!r}")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
        raise ConfigError(f"{d.where(key)}: {key!r} must be {'an integer' if integer else 'a number'}, got {v!r}")
    if v != v or (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ConfigError(f"{d.where(key)}: {key!r} = {v} out of range [{lo}, {hi}]")
    return v
