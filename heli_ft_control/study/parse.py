"""The spec-language helpers that study and tune specs share: the YAML loader, errors that name
the spec's key, numbers in a range, mappings of known keys, seed sets and the base file."""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import yaml

from heli_ft_control.errors import ConfigError
from heli_ft_control.param_files import FLOAT_EXP, read_param_file

SEED_SET_NAME = re.compile(r"^[A-Za-z0-9_-]+$")
SEED_MAX = 2**31 - 1


class SpecLoader(yaml.SafeLoader):
    """YAML 1.1 reads ``10:50`` as the base-60 integer 650; in a spec it is the seed range 10..49."""


_INT = "tag:yaml.org,2002:int"
SpecLoader.yaml_implicit_resolvers = {k: [(tag, rx) for tag, rx in v if tag != _INT]
                                       for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
SpecLoader.add_implicit_resolver(
    _INT, re.compile(r"^(?:[-+]?0b[0-1_]+|[-+]?0[0-7_]+|[-+]?(?:0|[1-9][0-9_]*)|[-+]?0x[0-9a-fA-F_]+)$"),
    list("-+0123456789"))
SpecLoader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_EXP, list("-+0123456789"))   # 1e9, as in a parameter file


def spec_where(path: Path, key: str, kind: str = "study spec") -> str:
    return f"{kind} {path}: key '{key}': "


def read_spec(path: Path, kind: str, keys: tuple[str, ...], required: tuple[str, ...]) -> dict:
    """The top-level mapping of a ``kind`` ("study spec", "tune spec") file: valid YAML, only
    ``keys`` (an unknown one named, with the closest known), every ``required`` one present."""
    import difflib

    from heli_ft_control.param_files import read_text
    try:
        raw = yaml.load(read_text(path, kind), Loader=SpecLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{kind} {path} is not valid YAML: {exc}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{kind} {path}: expected a mapping with keys {', '.join(keys)}")
    for k in raw:
        if k not in keys:
            close = difflib.get_close_matches(str(k), keys, n=1)
            raise ConfigError(f"{spec_where(path, k, kind)}unknown key (known: {', '.join(keys)})"
                              + (f"; did you mean '{close[0]}'?" if close else ""))
    for k in required:
        if k not in raw:
            raise ConfigError(f"{spec_where(path, k, kind)}missing (required)")
    return raw


def spec_number(path, key, value, lo=None, hi=None, integer=False, lo_open=False):
    w = spec_where(path, key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        raise ConfigError(f"{w}expected {'an integer' if integer else 'a number'}, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{w}{value!r} is not finite")
    if lo is not None and (value <= lo if lo_open else value < lo) or hi is not None and value > hi:
        raise ConfigError(f"{w}{value!r} out of range {'(' if lo_open else '['}{lo}, {hi}]")
    return value


def parse_seed_set(path: Path, name: str, value: Any) -> list[int]:
    key = f"seeds.{name}"
    w = spec_where(path, key)
    if not isinstance(name, str) or not SEED_SET_NAME.match(name):
        raise ConfigError(f"{w}a seed set name must be letters, digits, '_' or '-'")
    if isinstance(value, str):
        m = re.fullmatch(r"\s*(\d+)\s*:\s*(\d+)\s*", value)
        if not m:
            raise ConfigError(f"{w}expected 'A:B' (seeds A..B-1), an integer or a list of integers, got {value!r}")
        seeds = range(int(m.group(1)), int(m.group(2)))
    elif isinstance(value, int) and not isinstance(value, bool):
        seeds = [value]
    elif isinstance(value, list):
        if any(isinstance(s, bool) or not isinstance(s, int) for s in value):
            raise ConfigError(f"{w}expected a list of integers, got {value!r}")
        seeds = list(value)
    else:
        raise ConfigError(f"{w}expected 'A:B' (seeds A..B-1), an integer or a list of integers, got {value!r}")
    if not seeds:
        raise ConfigError(f"{w}seed set '{name}' is empty ({value!r})")
    bad = ([seeds[-1]] if seeds[-1] > SEED_MAX else []) if isinstance(seeds, range) else \
        [s for s in seeds if s < 0 or s > SEED_MAX]
    if bad:
        raise ConfigError(f"{w}seed {bad[0]} out of range [0, {SEED_MAX}]")
    if not isinstance(seeds, range) and len(set(seeds)) != len(seeds):
        raise ConfigError(f"{w}seed set '{name}' repeats a seed")
    return seeds


def spec_mapping(path, key, value, allowed) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f"{spec_where(path, key)}expected a mapping, got {value!r}")
    for k in value:
        if k not in allowed:
            raise ConfigError(f"{spec_where(path, f'{key}.{k}')}unknown key (known: {', '.join(allowed)})")
    return value


def spec_base(path: Path, raw: dict) -> tuple[Path, dict]:
    """The base parameter file a spec names (``base:``, relative to the spec's folder) and its
    sections; a ConfigError naming the spec's key otherwise (study and tune specs)."""
    if not isinstance(raw["base"], str):
        raise ConfigError(f"{spec_where(path, 'base')}expected a path, got {raw['base']!r}")
    base = Path(raw["base"])
    if not base.is_absolute():
        base = (path.parent / base).resolve()
    try:
        return base, read_param_file(base)
    except ConfigError as exc:
        raise ConfigError(f"{spec_where(path, 'base')}{exc}") from None

