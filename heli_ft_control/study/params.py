"""Dotted parameter names of a study or tune spec and overrides of a parameter file's sections.

Dotted names -> schema names: the first component is a node section of the parameter file
(``plant``, ``reference``, ``observer``, ``controller``) and the rest is the schema name in that
section (``plant.wind.sigma`` -> section ``plant``, parameter ``wind.sigma``); any other name is
a parameter of the common section ``/**`` (``model.m``, ``control_period``). ``seed``,
``duration``, ``controller.mode``, ``realtime`` and ``recorder.*`` cannot be swept (seed sets,
the ``duration`` key and ``controllers`` say those).
"""
from __future__ import annotations

import copy
import difflib
from typing import Any

from heli_ft_control.config import resolve
from heli_ft_control.errors import ConfigError
from heli_ft_control.schema import COMMON, SCHEMA, SCHEMA_BY_NAME, Param, check_value
from heli_ft_control.topics import NODES

NOT_SWEEPABLE = {"seed": "use the 'seeds' key", "duration": "use the 'duration' key",
                 "controller.mode": "use the 'controllers' key",
                 "controller.plugin": "list the plugin 'pkg.module:Class' under the 'controllers' key",
                 "realtime": "has no effect in process"}


def all_dotted_names() -> list[str]:
    names = [p.name for p in SCHEMA[COMMON]]
    for node in NODES:
        names += [f"{node}.{p.name}" for p in SCHEMA[node]]
    return names


def split_dotted(dotted: str, where: str = "") -> tuple[str, str, Param]:
    """'plant.wind.sigma' -> ('plant', 'wind.sigma', Param); '/**' for common names. ConfigError if unknown."""
    if not isinstance(dotted, str) or not dotted:
        raise ConfigError(f"{where}parameter name {dotted!r} is not a dotted name")
    first, _, rest = dotted.partition(".")
    if first in NODES and rest:
        section, name = first, rest
    else:
        section, name = COMMON, dotted
    param = SCHEMA_BY_NAME[section].get(name)
    if param is None:
        close = difflib.get_close_matches(dotted, all_dotted_names(), n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ConfigError(f"{where}unknown parameter '{dotted}'{hint}")
    if dotted in NOT_SWEEPABLE or section == "recorder":
        why = NOT_SWEEPABLE.get(dotted, "has no effect in process")
        raise ConfigError(f"{where}parameter '{dotted}' cannot be swept: {why}")
    return section, name, param


def check_override(dotted: str, value: Any, where: str = "") -> Any:
    """Validate one swept value against the schema (a scalar for a vector parameter fills every entry)."""
    _, _, param = split_dotted(dotted, where)
    if param.kind == "float_list" and isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value] * param.length
    return check_value(param, value, f"{where}'{dotted}': ")


def apply_overrides(sections: dict[str, dict[str, Any]], overrides: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """A copy of parameter-file ``sections`` (read_param_file's form) with dotted-name overrides set."""
    out = copy.deepcopy(sections)
    for dotted, value in overrides.items():
        section, name, _ = split_dotted(dotted)
        out.setdefault(section, {})[name] = value
    return out


def effective_value(sections: dict[str, dict[str, Any]], dotted: str) -> Any:
    """The value a run uses for ``dotted``: schema default, then /**, then the node section."""
    section, name, _ = split_dotted(dotted)
    node = "plant" if section == COMMON else section
    return resolve(sections, node)[name]
