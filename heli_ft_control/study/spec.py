"""The study spec: ``load_spec`` reads a study spec (YAML, docs/STUDY.md), validates every value
against the schema of heli_ft_control.config and builds the RunConfig of every cell (``Study``)
and every run (``Point``: a cell x a seed of a seed set x a controller) before anything runs.
Each section of the spec has its reader below; every error names the spec's key."""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path
from typing import Any

import yaml

from heli_ft_control import __version__
from heli_ft_control.config import RunConfig, run_config_from_sections
from heli_ft_control.control.laws import MODES
from heli_ft_control.control.plugins import BUILTIN_CONTROLLERS, check_controller
from heli_ft_control.errors import ConfigError
from heli_ft_control.metrics import AXES, CHATTER_CUTOFF, CONTROLLERS, METRICS, SETTLE_BAND, metric_columns, row_columns
from heli_ft_control.param_files import read_text
from heli_ft_control.schema import COMMON, SCHEMA_BY_NAME, Param, check_value
from heli_ft_control.study.params import apply_overrides, check_override, effective_value, split_dotted
from heli_ft_control.study.parse import SEED_MAX, parse_seed_set, read_spec, spec_base
from heli_ft_control.study.parse import spec_mapping as _mapping
from heli_ft_control.study.parse import spec_number as _number
from heli_ft_control.study.parse import spec_where as _where

SPEC_KEYS = ("name", "base", "duration", "controllers", "seeds", "sweep", "metrics", "statistics", "law_params")
SWEEP_KEYS = ("grid", "points")
STATISTICS_KEYS = ("bootstrap_resamples", "bootstrap_seed", "confidence", "ordering_metric", "compare", "primary")


@dataclass(frozen=True)
class Point:
    """One run: a cell of the sweep, a seed of a seed set, a controller."""
    key: str
    cell: int
    seed_set: str
    seed: int
    controller: str
    cfg: RunConfig
    ident: tuple            # (column, value) pairs that start the row
    settle_band: float
    chatter_cutoff: float
    spec: str = ""          # the controller to run: a registered name or "pkg.module:Class" (its label: controller)


@dataclass
class Study:
    path: Path
    raw: dict
    name: str
    base: Path
    base_text: str
    duration: float
    controllers: list[str]
    seed_sets: dict[str, list[int]]
    sweep_names: list[str]
    grid_names: list[str]
    grid_values: dict[str, list]
    cells: list[dict[str, Any]]             # effective value of every swept name per cell
    cell_configs: list[RunConfig]
    settle_band: float
    chatter_cutoff: float
    resamples: int
    bootstrap_seed: int
    confidence: float
    ordering_metric: str
    compare: list[str]
    primary: str
    points: list[Point] = field(default_factory=list)
    law_params: dict = field(default_factory=dict)      # law -> {dotted name: value} (resolved files)
    specs: dict[str, str] = field(default_factory=dict)     # controller label -> what runs
    plan_line: str = ""

    @property
    def plan_hash(self) -> str:
        doc = {"spec": self.raw, "base": self.base_text, "version": __version__}
        if self.law_params:             # only then: the hash of a study without them is unchanged
            doc["law_params"] = self.law_params
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()

    def columns(self) -> list[str]:
        return ["cell"] + self.sweep_names + ["seed_set", "seed", "controller", "end_time"] + row_columns()

    def param_of(self, dotted: str) -> Param:
        return split_dotted(dotted)[2]
def load_spec(path: str | Path, force: bool = False, jobs: int = 1) -> Study:
    """Read and validate a study spec; build every cell's RunConfig and the run list. ConfigError names the key.

    The plan is sized before it is built (``sim.plan.size_plan``: ``Study.plan_line``); above
    the limits it is refused unless ``force``. The sections are read in a fixed order (the
    first error found is the one reported)."""
    path = Path(path)
    raw, name = _read_raw(path)
    base, sections = spec_base(path, raw)
    base_text = read_text(base, "parameter file")
    base_cfg = run_config_from_sections(sections, str(base))
    duration = _duration(path, raw, base_cfg)
    controllers, specs = _controllers(path, raw, base_cfg)
    if not isinstance(raw["seeds"], dict) or not raw["seeds"]:
        raise ConfigError(f"{_where(path, 'seeds')}expected a non-empty mapping of seed set name -> 'A:B' or list")
    seed_sets = {str(n): parse_seed_set(path, n, v) for n, v in raw["seeds"].items()}

    grid_values, points = _sweep(path, raw)
    # the plan's size, before anything is built: cells x seeds x controllers
    n_cells = (math.prod(len(v) for v in grid_values.values()) if grid_values else 0) + len(points)
    n_seeds = sum(map(len, seed_sets.values()))
    from heli_ft_control.sim.plan import size_plan
    plan_line = size_plan({c: max(1, n_cells) * n_seeds for c in controllers}, duration, jobs, force,
                          f"study {name}")
    overrides = _overrides(path, grid_values, points)
    sweep_names: list[str] = []
    for o in overrides:
        sweep_names += [n for n in o if n not in sweep_names]

    settle_band, cutoff = _metric_options(path, raw)
    statistics = _statistics(path, raw)
    law_overrides = parse_law_params(path, raw.get("law_params"), controllers)
    cells, cfgs = _cell_configs(path, base, sections, duration, overrides, sweep_names)

    study = Study(path=path, raw=raw, name=name, base=base, base_text=base_text, duration=duration,
                  controllers=controllers, seed_sets=seed_sets, sweep_names=sweep_names,
                  grid_names=list(grid_values) if not points else [], grid_values=grid_values if not points else {},
                  cells=cells, cell_configs=cfgs, settle_band=settle_band, chatter_cutoff=cutoff,
                  specs=specs, plan_line=plan_line, law_params=law_overrides, **statistics)
    _add_points(study, sections, overrides)
    return study


def _read_raw(path: Path) -> tuple[dict, str]:
    """The spec's top-level mapping (known keys, the required ones present) and the study's name."""
    raw = read_spec(path, "study spec", SPEC_KEYS, ("base", "seeds"))
    name = raw.get("name", path.stem)
    if not isinstance(name, str):
        raise ConfigError(f"{_where(path, 'name')}expected a string, got {name!r}")
    return raw, name


def _duration(path: Path, raw: dict, base_cfg: RunConfig) -> float:
    """``duration``: the spec's, else the base file's; checked against the schema's range."""
    duration = raw.get("duration", base_cfg.duration)
    _number(path, "duration", duration)
    try:
        check_value(SCHEMA_BY_NAME[COMMON]["duration"], duration, "")
    except ConfigError as exc:
        raise ConfigError(f"{_where(path, 'duration')}{exc}") from None
    return float(duration)


def _controllers(path: Path, raw: dict, base_cfg: RunConfig) -> tuple[list[str], dict[str, str]]:
    """``controllers``: built-in laws and plugins "pkg.module:Class" (a plugin's rows are labelled by
    its name); without the key, the base file's controller.plugin if it sets one, else all three
    laws. The labels in law order then the plugins, and label -> what runs."""
    file_plugin = base_cfg.controller.mode if base_cfg.controller.mode not in BUILTIN_CONTROLLERS else None
    controllers = raw.get("controllers", [file_plugin] if file_plugin else list(CONTROLLERS))
    if isinstance(controllers, str):
        controllers = [controllers]
    if not isinstance(controllers, list) or not controllers:
        raise ConfigError(f"{_where(path, 'controllers')}expected a non-empty list of {list(MODES)} "
                          "or plugins 'pkg.module:Class'")
    specs: dict[str, str] = {}
    for c in controllers:
        if not isinstance(c, str) or (c not in MODES and ":" not in c):
            raise ConfigError(f"{_where(path, 'controllers')}{c!r} is not one of {list(MODES)} "
                              "nor a plugin 'pkg.module:Class'")
        try:
            label = check_controller(c)
        except ConfigError as exc:
            where = 'controllers' if 'controllers' in raw else 'base'
            raise ConfigError(f"{_where(path, where)}{exc}") from None
        if label in specs:
            raise ConfigError(f"{_where(path, 'controllers')}{c!r}: a controller named {label!r} is listed already")
        specs[label] = c
    return [c for c in MODES if c in specs] + [c for c in specs if c not in MODES], specs


def _sweep(path: Path, raw: dict) -> tuple[dict[str, list], list]:
    """``sweep``: the checked values of ``grid`` (a cross product) and the raw ``points``."""
    sweep = _mapping(path, "sweep", raw.get("sweep"), SWEEP_KEYS)
    grid = sweep.get("grid") or {}
    points = sweep.get("points") or []
    if not isinstance(grid, dict):
        raise ConfigError(f"{_where(path, 'sweep.grid')}expected a mapping of dotted name -> list of values")
    if not isinstance(points, list):
        raise ConfigError(f"{_where(path, 'sweep.points')}expected a list of mappings of dotted name -> value")
    grid_values: dict[str, list] = {}
    for dotted, values in grid.items():
        key = f"sweep.grid.{dotted}"
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{_where(path, key)}expected a non-empty list of values, got {values!r}")
        grid_values[dotted] = [check_override(dotted, v, _where(path, key)) for v in values]
        seen = []
        for v in grid_values[dotted]:
            if v in seen:
                raise ConfigError(f"{_where(path, key)}value {v!r} is listed twice (its cells would run twice)")
            seen.append(v)
    return grid_values, points


def _overrides(path: Path, grid_values: dict[str, list], points: list) -> list[dict[str, Any]]:
    """The overrides of every cell: the grid's cross product, then the points; no two alike."""
    overrides: list[dict[str, Any]] = []
    if grid_values:
        names = list(grid_values)
        overrides += [dict(zip(names, combo)) for combo in product(*(grid_values[n] for n in names))]
    for i, pt in enumerate(points):
        key = f"sweep.points[{i}]"
        if not isinstance(pt, dict) or not pt:
            raise ConfigError(f"{_where(path, key)}expected a non-empty mapping of dotted name -> value, got {pt!r}")
        overrides.append({d: check_override(d, v, _where(path, f"{key}.{d}")) for d, v in pt.items()})
    if not overrides:
        overrides = [{}]
    seen_cells: dict[str, int] = {}
    for i, o in enumerate(overrides):
        key = json.dumps(sorted(o.items()), default=str)
        if key in seen_cells:
            raise ConfigError(f"study spec {path}: key 'sweep': cells {seen_cells[key]} and {i} are the same "
                              f"({', '.join(f'{k}={v}' for k, v in o.items())}); each would run twice")
        seen_cells[key] = i
    return overrides


def _metric_options(path: Path, raw: dict) -> tuple[float, float]:
    """``metrics``: the settling band and the chattering cutoff."""
    mopts = _mapping(path, "metrics", raw.get("metrics"), ("settling_band", "chatter_cutoff"))
    settle_band = float(_number(path, "metrics.settling_band", mopts.get("settling_band", SETTLE_BAND), 0.0, 1e6, lo_open=True))
    cutoff = float(_number(path, "metrics.chatter_cutoff", mopts.get("chatter_cutoff", CHATTER_CUTOFF), 0.0, 1e6, lo_open=True))
    return settle_band, cutoff


def _statistics(path: Path, raw: dict) -> dict[str, Any]:
    """``statistics``: the Study fields of the summary's statistics, checked."""
    sopts = _mapping(path, "statistics", raw.get("statistics"), STATISTICS_KEYS)
    resamples = _number(path, "statistics.bootstrap_resamples", sopts.get("bootstrap_resamples", 2000), 100, 10**6, integer=True)
    bseed = _number(path, "statistics.bootstrap_seed", sopts.get("bootstrap_seed", 20190101), 0, SEED_MAX, integer=True)
    confidence = float(_number(path, "statistics.confidence", sopts.get("confidence", 0.95), 0.0, 0.999, lo_open=True))
    ordering_metric = sopts.get("ordering_metric", "mean_abs")
    if ordering_metric not in METRICS + ("settling_time",):
        raise ConfigError(f"{_where(path, 'statistics.ordering_metric')}{ordering_metric!r} is not one of "
                          f"{list(METRICS) + ['settling_time']}")
    numeric = [c for c in metric_columns() if c not in ("diverged", "divergence_reason", "divergence_time")]
    compare = sopts.get("compare", [f"{ax}_mean_abs" for ax in AXES] + ["norm_itae"])
    if not isinstance(compare, list) or not compare:
        raise ConfigError(f"{_where(path, 'statistics.compare')}expected a non-empty list of metric columns")
    for c in compare:
        if c not in numeric:
            raise ConfigError(f"{_where(path, 'statistics.compare')}{c!r} is not a metric column "
                              f"(e.g. {', '.join(numeric[:4])}, norm_itae, collective_tv_rate)")
    primary = sopts.get("primary", "norm_itae")
    if primary not in numeric:
        raise ConfigError(f"{_where(path, 'statistics.primary')}{primary!r} is not a metric column")
    return {"resamples": resamples, "bootstrap_seed": bseed, "confidence": confidence,
            "ordering_metric": ordering_metric, "compare": compare, "primary": primary}


def _cell_configs(path: Path, base: Path, sections: dict, duration: float, overrides: list[dict[str, Any]],
                  sweep_names: list[str]) -> tuple[list[dict[str, Any]], list[RunConfig]]:
    """Every cell's configuration, validated as a whole (cross-parameter checks of config.py), and
    the effective value of every swept name in it."""
    cells, cfgs = [], []
    for i, o in enumerate(overrides):
        sec = apply_overrides(sections, o)
        sec.setdefault(COMMON, {})["duration"] = duration
        label = ", ".join(f"{k}={v}" for k, v in o.items()) or "base"
        try:
            cfg = run_config_from_sections(sec, f"{base} with {label}")
        except ConfigError as exc:
            raise ConfigError(f"study spec {path}: sweep cell {i} ({label}): {exc}") from None
        cells.append({n: effective_value(sec, n) for n in sweep_names})
        cfgs.append(cfg)
    return cells, cfgs


def _add_points(study: Study, sections: dict, overrides: list[dict[str, Any]]) -> None:
    """The run list: every cell x seed set x seed x controller, in that order; a law with
    ``law_params`` runs its own configuration (its parameters under the cell's sweep values)."""
    path, law_overrides = study.path, study.law_params
    for ci, cfg in enumerate(study.cell_configs):
        law_cfg = {}
        for ctrl in law_overrides:
            sec = apply_overrides(apply_overrides(sections, law_overrides[ctrl]), overrides[ci])
            sec.setdefault(COMMON, {})["duration"] = study.duration
            try:
                law_cfg[ctrl] = run_config_from_sections(sec, f"{study.base} with law_params.{ctrl}")
            except ConfigError as exc:
                raise ConfigError(f"study spec {path}: law_params.{ctrl}, cell {ci}: {exc}") from None
        for set_name, seeds in study.seed_sets.items():
            for seed in seeds:
                for ctrl in study.controllers:
                    ccfg = law_cfg.get(ctrl, cfg)
                    ident = (("cell", ci),) + tuple((n, study.cells[ci][n]) for n in study.sweep_names) + (
                        ("seed_set", set_name), ("seed", seed), ("controller", ctrl))
                    study.points.append(Point(key=f"c{ci:04d}_{set_name}_s{seed}_{ctrl}", cell=ci, seed_set=set_name,
                                              seed=seed, controller=ctrl, cfg=ccfg.with_seed(seed), ident=ident,
                                              settle_band=study.settle_band, chatter_cutoff=study.chatter_cutoff,
                                              spec=study.specs[ctrl]))


def parse_law_params(path: Path, value: Any, controllers: list[str]) -> dict[str, dict[str, Any]]:
    """``law_params``: {law: {dotted name: value} or a tuned parameter file (``tune``'s
    ``tuned/<law>.yaml``: its ``parameters`` mapping)}, the parameters of that law's runs on
    top of the base and under the sweep. Checked against the schema like a sweep."""
    out: dict[str, dict[str, Any]] = {}
    for law, v in _mapping(path, "law_params", value, controllers).items():
        key = f"law_params.{law}"
        if isinstance(v, str):
            f = Path(v) if Path(v).is_absolute() else (path.parent / v)
            try:
                doc = yaml.safe_load(f.read_text())
            except (OSError, yaml.YAMLError) as exc:
                raise ConfigError(f"{_where(path, key)}cannot read {f}: {exc}") from None
            if not isinstance(doc, dict) or not isinstance(doc.get("parameters"), dict):
                raise ConfigError(f"{_where(path, key)}{f} has no 'parameters' mapping")
            v = doc["parameters"]
        if not isinstance(v, dict):
            raise ConfigError(f"{_where(path, key)}expected a mapping of dotted name -> value or a file, got {v!r}")
        out[law] = {d: check_override(d, x, _where(path, f"{key}.{d}")) for d, x in v.items()}
    return out
