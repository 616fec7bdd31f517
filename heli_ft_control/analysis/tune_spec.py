"""The tune spec (YAML, docs/STUDY.md "Tuning"): its keys, checked, as a :class:`TuneSpec`.

A spec names a base parameter file, the laws, a tuning seed set, the budget (trials per law),
the objective and the sampler's seed, and optionally a held-out seed set and the parameters
of each law to tune (default: the law's ``tunables``, heli_ft_control.control.laws.Tunable).
heli_ft_control.analysis.tune runs it.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from heli_ft_control import __version__
from heli_ft_control.config import run_config_from_sections
from heli_ft_control.control.laws import MODES, Tunable
from heli_ft_control.control.plugins import CONTROLLERS, load_class
from heli_ft_control.errors import ConfigError
from heli_ft_control.metrics import metric_columns
from heli_ft_control.schema import check_value
from heli_ft_control.study.params import split_dotted
from heli_ft_control.study.parse import parse_seed_set, read_spec, spec_base
from heli_ft_control.study.parse import spec_mapping as _mapping
from heli_ft_control.study.parse import spec_number as _number
from heli_ft_control.study.parse import spec_where as _where

SPEC_KEYS = ("name", "base", "duration", "laws", "seeds", "budget", "objective", "sampler", "parameters", "heldout")
OBJECTIVE_KEYS = ("metric", "statistic", "divergence_penalty", "divergence_grading", "effort_max")
GRADINGS = ("flat", "time")
EFFORT = ("collective_effort", "longitudinal_effort", "lateral_effort", "pedal_effort")
DB = "tune.db"
META = "tune.json"


@dataclass
class TuneSpec:
    path: Path
    raw: dict
    name: str
    base: Path
    base_text: str
    sections: dict
    duration: float
    laws: list[str]
    seeds: list[int]
    budget: int
    metric: str = "norm_itae"
    statistic: str = "median"
    divergence_penalty: float = 1.0e4
    divergence_grading: str = "flat"
    effort_max: float | None = None
    sampler_seed: int = 0
    startup_trials: int = 8
    tunables: dict[str, list[Tunable]] = field(default_factory=dict)
    heldout_seeds: list[int] | None = None
    heldout_duration: float | None = None

    @property
    def plan_hash(self) -> str:
        doc = {"spec": self.raw, "base": self.base_text, "version": __version__}
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def _tunable(path: Path, key: str, item: Any) -> Tunable:
    w = _where(path, key)
    if isinstance(item, Tunable):
        t = item
    elif isinstance(item, dict) and set(item) <= {"name", "low", "high", "log"} and {"name", "low", "high"} <= set(item):
        t = Tunable(item["name"], item["low"], item["high"], bool(item.get("log", False)))
    elif isinstance(item, (list, tuple)) and len(item) in (3, 4):
        t = Tunable(item[0], item[1], item[2], bool(item[3]) if len(item) == 4 else False)
    else:
        raise ConfigError(f"{w}expected {{name, low, high, log}}, got {item!r}")
    if not isinstance(t.name, str):
        raise ConfigError(f"{w}name {t.name!r} is not a dotted name")
    low = float(_number(path, f"{key}.low", t.low))
    high = float(_number(path, f"{key}.high", t.high))
    if not low < high:
        raise ConfigError(f"{w}low {low} must be below high {high}")
    if t.log and low <= 0:
        raise ConfigError(f"{w}a log-scale range needs low > 0, got {low}")
    dotted, index = parse_index(t.name, w)
    _, _, param = split_dotted(dotted, w)
    if param.kind not in ("float", "int", "float_list"):
        raise ConfigError(f"{w}parameter '{dotted}' is not numeric")
    if index is not None and (param.kind != "float_list" or index >= param.length):
        raise ConfigError(f"{w}'{t.name}': '{dotted}' has no entry {index}")
    for v in (low, high):
        check_value(param, [v] * param.length if param.kind == "float_list" else v, f"{w}'{t.name}': ")
    return Tunable(t.name, low, high, bool(t.log))


def parse_index(name: str, where: str = "") -> tuple[str, int | None]:
    """'controller.beta[2]' -> ('controller.beta', 2); 'observer.L_force' -> (..., None)."""
    if name.endswith("]") and "[" in name:
        base, _, idx = name[:-1].rpartition("[")
        if not idx.isdigit():
            raise ConfigError(f"{where}'{name}': the index must be a non-negative integer")
        return base, int(idx)
    return name, None


def law_tunables(law: str) -> tuple:
    """The ``tunables`` a law's class declares (empty when it declares none)."""
    cls = load_class(law, CONTROLLERS, "controller")
    return tuple(getattr(cls, "tunables", ()) or ())


def load_tune_spec(path: str | Path) -> TuneSpec:
    """Read and validate a tune spec; ConfigError names the key."""
    path = Path(path)
    raw = read_spec(path, "tune spec", SPEC_KEYS, ("base", "laws", "seeds", "budget"))
    name = raw.get("name", path.stem)
    base, sections = spec_base(path, raw)
    try:
        base_cfg = run_config_from_sections(sections, str(base))
    except ConfigError as exc:
        raise ConfigError(f"{_where(path, 'base')}{exc}") from None
    duration = float(_number(path, "duration", raw.get("duration", base_cfg.duration), 0.0, 3600.0, lo_open=True))
    laws = raw["laws"]
    if isinstance(laws, str):
        laws = [laws]
    if not isinstance(laws, list) or not laws or len(set(laws)) != len(laws):
        raise ConfigError(f"{_where(path, 'laws')}expected a non-empty list of distinct laws (registered: {list(MODES)} "
                          "or 'pkg.module:Class')")
    for law in laws:
        try:
            load_class(law, CONTROLLERS, "controller")
        except ConfigError as exc:
            raise ConfigError(f"{_where(path, 'laws')}{exc}") from None
    seeds = parse_seed_set(path, "tuning", raw["seeds"])
    budget = _number(path, "budget", raw["budget"], 1, 100000, integer=True)
    obj = _mapping(path, "objective", raw.get("objective"), OBJECTIVE_KEYS)
    metric = obj.get("metric", "norm_itae")
    numeric = [c for c in metric_columns() if c not in ("diverged", "divergence_reason", "divergence_time")]
    if metric not in numeric:
        raise ConfigError(f"{_where(path, 'objective.metric')}{metric!r} is not a metric column (e.g. norm_itae)")
    statistic = obj.get("statistic", "median")
    if statistic not in ("median", "mean"):
        raise ConfigError(f"{_where(path, 'objective.statistic')}expected 'median' or 'mean', got {statistic!r}")
    penalty = float(_number(path, "objective.divergence_penalty", obj.get("divergence_penalty", 1.0e4), 0.0, 1e300,
                            lo_open=True))
    grading = obj.get("divergence_grading", "flat")
    if grading not in GRADINGS:
        raise ConfigError(f"{_where(path, 'objective.divergence_grading')}expected one of {', '.join(GRADINGS)}, "
                          f"got {grading!r}")
    effort_max = obj.get("effort_max")
    if effort_max is not None:
        effort_max = float(_number(path, "objective.effort_max", effort_max, 0.0, 1e300, lo_open=True))
    smp = _mapping(path, "sampler", raw.get("sampler"), ("seed", "startup_trials"))
    sampler_seed = _number(path, "sampler.seed", smp.get("seed", 0), 0, 2**31 - 1, integer=True)
    startup = _number(path, "sampler.startup_trials", smp.get("startup_trials", min(8, budget)), 0, 100000, integer=True)
    params = _mapping(path, "parameters", raw.get("parameters"), laws)
    tunables: dict[str, list[Tunable]] = {}
    for law in laws:
        declared = params.get(law, law_tunables(law))
        key = f"parameters.{law}"
        if not isinstance(declared, (list, tuple)) or not declared:
            raise ConfigError(f"{_where(path, key)}law {law!r} declares no tunable parameters: give a list of "
                              "{name, low, high, log} here")
        tunables[law] = [_tunable(path, f"{key}[{i}]", t) for i, t in enumerate(declared)]
    held = _mapping(path, "heldout", raw.get("heldout"), ("seeds", "duration"))
    heldout_seeds = parse_seed_set(path, "heldout", held["seeds"]) if "seeds" in held else None
    heldout_duration = float(_number(path, "heldout.duration", held.get("duration", duration), 0.0, 3600.0,
                                     lo_open=True))
    if heldout_seeds is not None and set(heldout_seeds) & set(seeds):
        raise ConfigError(f"{_where(path, 'heldout.seeds')}held-out seeds overlap the tuning seeds")
    return TuneSpec(path=path, raw=raw, name=name, base=base, base_text=base.read_text(), sections=sections,
                    duration=duration, laws=laws, seeds=seeds, budget=budget, metric=metric, statistic=statistic,
                    divergence_penalty=penalty, divergence_grading=grading, effort_max=effort_max, sampler_seed=sampler_seed,
                    startup_trials=startup, tunables=tunables, heldout_seeds=heldout_seeds,
                    heldout_duration=heldout_duration)
