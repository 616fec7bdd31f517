"""Scenarios and suites as data: ``scenarios/*.yaml`` and ``scenarios/suites/*.yaml``.

A scenario names an airframe, a reference, disturbances, faults, a sensor preset and a
duration, on top of a base parameter file (default: config/scenario.yaml). Every value is a
schema parameter (heli_ft_control.config.SCHEMA) and is checked like a parameter file's:

    name: hover_turbulence           # = the file's stem
    description: one line
    base: ../config/scenario.yaml    # optional, relative to the scenario file
    airframe: representative         # plant.airframe
    duration: 20.0
    sensors: ideal                   # plant.sensors.preset
    reference: {kind: hover}         # reference.<name>
    wind: {enabled: false}           # plant.wind.<name> (the paper's Gauss-Markov wind)
    disturbances:                    # plant.<name>: turbulence.*, gust.*, wind_step.*
      turbulence: {enabled: true, intensity: moderate}
    faults: {payload_time: 5.0, payload_scale: 1.2}    # plant.fault.<name>
    params: {plant.uncertainty: 0.2}                   # any other schema parameter by dotted name

A suite lists scenarios with a rationale each (docs/SCENARIOS.md), and may name the base
parameter file of every scenario that does not name its own (e.g. another airframe with its
servo limits and a sensor preset; ``benchmark --base FILE`` does the same from the command line):

    name: standard
    base: ../../config/r50_scenario.yaml     # optional, relative to the suite file
    scenarios:
      - {name: hover_calm, rationale: ...}
"""
from __future__ import annotations

import copy
import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from heli_ft_control.config import RunConfig, run_config_from_sections
from heli_ft_control.errors import ConfigError
from heli_ft_control.param_files import default_config_path, expand_airframe, read_param_file
from heli_ft_control.schema import AIRFRAME, COMMON, SCHEMA_BY_NAME, check_value
from heli_ft_control.topics import NODES

SCENARIO_KEYS = ("name", "description", "base", "airframe", "duration", "sensors", "reference", "wind",
                 "disturbances", "faults", "params")
# mapping key -> (section, prefix of the schema name)
_GROUPS = {"reference": ("reference", ""), "wind": ("plant", "wind."), "disturbances": ("plant", ""),
           "faults": ("plant", "fault.")}
_DISTURBANCE_GROUPS = ("turbulence", "gust", "wind_step")


def scenario_dir() -> Path:
    """scenarios/ of the source tree, else of the installed share directory."""
    return default_config_path("scenario.yaml").parent.parent / "scenarios"


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def dotted_param(dotted: str, where: str = "") -> tuple[str, str]:
    """(section, schema name) of a dotted name ('plant.wind.sigma' -> ('plant', 'wind.sigma'))."""
    first, _, rest = dotted.partition(".")
    section, name = (first, rest) if first in NODES and rest else (COMMON, dotted)
    if name not in SCHEMA_BY_NAME[section] and dotted in SCHEMA_BY_NAME[COMMON]:
        section, name = COMMON, dotted          # a /** parameter with a node's prefix (plant.airframe)
    if name not in SCHEMA_BY_NAME[section]:
        known = [n for s in SCHEMA_BY_NAME for n in ((f"{s}.{p}" if s != COMMON else p) for p in SCHEMA_BY_NAME[s])]
        close = difflib.get_close_matches(dotted, known, n=3)
        raise ConfigError(f"{where}unknown parameter '{dotted}'" + (f" (did you mean {', '.join(close)}?)" if close else ""))
    return section, name


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    path: Path
    base: Path
    overrides: dict[str, Any] = field(default_factory=dict)      # dotted name -> checked value

    def sections(self) -> dict[str, dict[str, Any]]:
        """The base file's sections with the scenario's values set (read_param_file's form).

        A scenario that names another airframe than its base gets that airframe's values over
        the base's (its rotor lag, servo limits, model), not under them: base < airframe <
        the scenario's own values. (A parameter file that names its airframe itself keeps its
        own values over the airframe's: config.expand_airframe.)"""
        base = self.base.resolve()
        sec = copy.deepcopy(read_param_file(base, expand=False))
        frame = self.overrides.get(AIRFRAME)
        if frame and frame != sec.get(COMMON, {}).get(AIRFRAME):
            sec = expand_airframe(sec, base.parent, (base,))
            over = expand_airframe({COMMON: {AIRFRAME: frame}}, base.parent, (base,))
            for section, values in over.items():
                sec.setdefault(section, {}).update(values)
        for dotted, value in self.overrides.items():
            section, name = dotted_param(dotted)
            sec.setdefault(section, {})[name] = value
        return expand_airframe(sec, base.parent, (base,))

    def config(self, seed: int | None = None) -> RunConfig:
        cfg = run_config_from_sections(self.sections(), f"scenario {self.name}")
        return cfg if seed is None else cfg.with_seed(seed)


def scenario_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or "/" in str(name_or_path):
        if not p.is_file():
            raise ConfigError(f"scenario file {p} does not exist")
        return p
    path = scenario_dir() / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ConfigError(f"no scenario '{name_or_path}' (known: {', '.join(list_scenarios())})")
    return path


def list_scenarios() -> list[str]:
    return sorted(p.stem for p in scenario_dir().glob("*.yaml"))


def _read_yaml(path: Path, what: str) -> dict:
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{what} {path} is not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{what} {path}: expected a mapping")
    return doc


def load_scenario(name_or_path: str | Path, default_base: str | Path | None = None) -> Scenario:
    """Read and check a scenario (every value against the schema; the whole run configuration built once).
    ``default_base``: the base parameter file when the scenario names none (else config/scenario.yaml)."""
    path = scenario_path(name_or_path)
    doc = _read_yaml(path, "scenario")
    where = f"scenario {path}: "
    for k in doc:
        if k not in SCENARIO_KEYS:
            close = difflib.get_close_matches(str(k), SCENARIO_KEYS, n=1)
            raise ConfigError(f"{where}unknown key '{k}' (known: {', '.join(SCENARIO_KEYS)})"
                              + (f"; did you mean '{close[0]}'?" if close else ""))
    name = doc.get("name", path.stem)
    if name != path.stem:
        raise ConfigError(f"{where}'name' {name!r} differs from the file name {path.stem!r}")
    base = Path(doc.get("base", "")) if doc.get("base") else Path(default_base or default_config_path())
    if not base.is_absolute() and doc.get("base"):
        base = (path.parent / base).resolve()
    if not base.is_file():
        raise ConfigError(f"{where}base parameter file {base} does not exist")
    flat: dict[str, Any] = {}
    for key, dotted in (("airframe", "plant.airframe"), ("duration", "duration"), ("sensors", "plant.sensors.preset")):
        if key in doc:
            flat[dotted] = doc[key]
    for key, (section, prefix) in _GROUPS.items():
        group = doc.get(key) or {}
        if not isinstance(group, dict):
            raise ConfigError(f"{where}'{key}' must be a mapping of parameter -> value")
        if key == "disturbances":
            for g in group:
                if g not in _DISTURBANCE_GROUPS:
                    raise ConfigError(f"{where}'disturbances.{g}': unknown (known: {', '.join(_DISTURBANCE_GROUPS)})")
        for pname, value in _flatten(group).items():
            flat[f"{section}.{prefix}{pname}"] = value
    params = doc.get("params") or {}
    if not isinstance(params, dict):
        raise ConfigError(f"{where}'params' must be a mapping of dotted name -> value")
    flat.update(params)
    checked = {}
    for dotted, value in flat.items():
        section, pname = dotted_param(dotted, where)
        checked[dotted] = check_value(SCHEMA_BY_NAME[section][pname], value, f"{where}'{dotted}': ")
    scn = Scenario(name=name, description=str(doc.get("description", "")), path=path, base=base, overrides=checked)
    scn.config()        # cross-parameter checks of config.py
    return scn


@dataclass(frozen=True)
class Suite:
    name: str
    path: Path
    scenarios: tuple[Scenario, ...]
    rationale: dict[str, str]
    base: Path | None = None        # the base of every scenario that names none (None: config/scenario.yaml)


SUITE_KEYS = ("name", "description", "base", "scenarios")


def load_suite(name_or_path: str | Path, base: str | Path | None = None) -> Suite:
    """Read a suite and every scenario in it. ``base`` (e.g. ``benchmark --base``) replaces the
    suite's own ``base:``; either is the base parameter file of each scenario that names none."""
    p = Path(name_or_path)
    if p.suffix not in (".yaml", ".yml") and "/" not in str(name_or_path):
        p = scenario_dir() / "suites" / f"{name_or_path}.yaml"
        if not p.is_file():
            known = sorted(q.stem for q in (scenario_dir() / "suites").glob("*.yaml"))
            raise ConfigError(f"no suite '{name_or_path}' (known: {', '.join(known)})")
    elif not p.is_file():
        raise ConfigError(f"suite file {p} does not exist")
    doc = _read_yaml(p, "suite")
    for k in doc:
        if k not in SUITE_KEYS:
            raise ConfigError(f"suite {p}: unknown key '{k}' (known: {', '.join(SUITE_KEYS)})")
    if base is None and doc.get("base"):
        base = Path(str(doc["base"]))
        base = base if base.is_absolute() else (p.parent / base).resolve()
    if base is not None:
        base = Path(base).resolve()
        if not base.is_file():
            raise ConfigError(f"suite {p}: base parameter file {base} does not exist")
    items = doc.get("scenarios")
    if not isinstance(items, list) or not items:
        raise ConfigError(f"suite {p}: 'scenarios' must be a non-empty list of {{name, rationale}}")
    scns, why = [], {}
    for i, it in enumerate(items):
        if not isinstance(it, dict) or "name" not in it or not isinstance(it.get("rationale"), str):
            raise ConfigError(f"suite {p}: scenarios[{i}] must be a mapping with 'name' and 'rationale'")
        name = str(it["name"])
        # a name under scenarios/, or a scenario file relative to the suite file
        scns.append(load_scenario(p.parent / name if name.endswith((".yaml", ".yml")) else name, base))
        why[scns[-1].name] = it["rationale"]
    return Suite(name=str(doc.get("name", p.stem)), path=p, scenarios=tuple(scns), rationale=why, base=base)
