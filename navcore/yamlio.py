"""One YAML reader for every pigtwin input file (scenarios, families, pipeline specs, noise files, pigs).

``load_yaml(text, source)`` is ``yaml.safe_load`` (no tags that run code) plus:

- **size limits** (documented in README "Input limits"): at most ``MAX_YAML_BYTES`` of text and at
  most ``MAX_YAML_NODES`` nodes *after alias expansion* (a few hundred bytes of nested aliases,
  "billion laughs", would otherwise expand to gigabytes as soon as anything walks or prints the
  data), and no recursive aliases;
- **floats as people write them**: YAML 1.1 (PyYAML) reads ``1.0e6`` or ``1e-3`` as text because its
  float pattern wants a sign in the exponent; here any decimal number with an exponent is a float.

Errors are ``InputError`` naming the file (one line, exit 2 at the command line).
"""
from __future__ import annotations

import re

import yaml

from .errors import InputError

MAX_YAML_BYTES = 4 * 1024 * 1024      # 4 MiB of YAML text
MAX_YAML_NODES = 200_000              # scalars + sequences + mappings, aliases expanded

_FLOAT_RE = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                            |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                            |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                            |[-+]?\.(?:inf|Inf|INF)
                            |\.(?:nan|NaN|NAN))$""", re.X)


class _Loader(yaml.SafeLoader):
    """SafeLoader with an exponent-friendly float resolver and an alias-expansion budget."""


_Loader.yaml_implicit_resolvers = {k: [r for r in v if r[0] != "tag:yaml.org,2002:float"]
                                   for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


def _expanded_size(root, limit: int) -> int:
    """Number of nodes of the document with every alias expanded (stops counting above ``limit``);
    raises ValueError on a recursive alias."""
    memo: dict[int, int] = {}
    active: set[int] = set()

    def size(node) -> int:
        key = id(node)
        if key in memo:
            return memo[key]
        if key in active:
            raise ValueError("recursive alias")
        active.add(key)
        n = 1
        if isinstance(node, yaml.SequenceNode):
            for child in node.value:
                n += size(child)
                if n > limit:
                    break
        elif isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                n += size(k) + size(v)
                if n > limit:
                    break
        active.discard(key)
        memo[key] = n
        return n

    import sys

    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 20000))
    try:
        return size(root)
    except RecursionError:
        raise ValueError("nested too deeply") from None
    finally:
        sys.setrecursionlimit(old)


def load_yaml(text, source="<memory>"):
    """Parse YAML text (str or bytes) safely with the limits above; returns the Python data."""
    if isinstance(text, bytes):
        if len(text) > MAX_YAML_BYTES:
            raise InputError(f"YAML file larger than {MAX_YAML_BYTES // (1024 * 1024)} MiB", path=source)
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as e:
            raise InputError(f"not UTF-8 text (byte {e.start})", path=source) from None
    if len(text) > MAX_YAML_BYTES:
        raise InputError(f"YAML file larger than {MAX_YAML_BYTES // (1024 * 1024)} MiB", path=source)
    if "\x00" in text:
        raise InputError("not a text file (NUL byte)", path=source)
    try:
        loader = _Loader(text)
    except yaml.YAMLError as e:
        raise InputError(f"not valid YAML: {' '.join(str(e).split())[:160]}", path=source) from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        try:
            n = _expanded_size(node, MAX_YAML_NODES)
        except ValueError as e:
            raise InputError(f"YAML aliases: {e}", path=source) from None
        if n > MAX_YAML_NODES:
            raise InputError(f"YAML expands to more than {MAX_YAML_NODES} nodes (aliases); "
                             "limit documented in README, 'Input limits'", path=source)
        return loader.construct_document(node)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        what = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise InputError(f"not valid YAML{where}: {' '.join(str(what).split())[:160]}", path=source) from None
    except RecursionError:
        raise InputError("YAML nested too deeply", path=source) from None
    finally:
        loader.dispose()


def read_yaml_file(path, what: str = "file"):
    """Read and parse a YAML file: not found / a folder / unreadable / not text -> InputError."""
    from pathlib import Path

    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} not found", path=p)
    if not p.is_file():
        raise InputError(f"{what} is not a regular file", path=p)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_YAML_BYTES + 1)
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", path=p) from None
    return load_yaml(raw, source=p)
