"""Tuning with the same budget for every law: the objective, the optuna loop, the tuned files (the spec: analysis.tune_spec).

A tune spec (YAML, docs/STUDY.md "Tuning") names a base parameter file, the laws, a tuning
seed set, the budget (trials per law; one trial = one parameter set flown on every tuning
seed), the objective and the sampler's seed, and optionally a held-out seed set. For each
law, ``tune_law`` runs an optuna study (TPE sampler) on an RDB storage in the output folder
(``tune.db``, sqlite) until the law has ``budget`` complete trials; an interrupted run
continues with ``--resume`` where it stopped and reaches the same result: the sampler of
trial i is seeded with ``sampler_seed + i`` (i = the number of complete trials before it),
so each suggestion depends only on the complete trials, not on how many processes came
before. The objective of a trial (lower is better):

  value of a run = its metric (default ``norm_itae``, the ITAE on ||e||) if it finished,
                   ``divergence_penalty`` if it diverged (counted, not dropped;
                   ``divergence_grading: time`` grades it by when: ``diverged_value``);
  objective      = the median (or mean) of the values over the tuning seeds;
  constraint     = optional: the median over the seeds of the summed control effort
                   (sum of int u^2 dt over the four channels, a diverged run counted as
                   infinite) minus ``effort_max``, <= 0 to be feasible (optuna's
                   ``constraints_func``: a feasible trial beats every infeasible one).

The parameters a law may be tuned in are its ``tunables`` (heli_ft_control.control.laws.Tunable)
or the spec's ``parameters.<law>`` list. Results: ``tuned/<law>.yaml`` (the best parameters
as dotted names, the objective, the budget), ``tune.json`` (every law: budget, complete
trials, runs, best value, wall time), and after tuning a held-out study of the tuned laws
(``heldout/``, a ``study`` with ``law_params`` pointing at the tuned files).
"""
from __future__ import annotations

import copy
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from heli_ft_control import __version__
from heli_ft_control.analysis.tune_spec import DB, EFFORT, META, TuneSpec, parse_index
from heli_ft_control.config import run_config_from_sections
from heli_ft_control.control.laws import MODES
from heli_ft_control.errors import ConfigError
from heli_ft_control.schema import COMMON
from heli_ft_control.sim.pool import ignore_sigint
from heli_ft_control.study.params import apply_overrides, effective_value, split_dotted
from heli_ft_control.study.store import holds_same_record, write_json_atomic

# --- one trial ------------------------------------------------------------------------------------------------

def overrides_of(spec: TuneSpec, law: str, values: dict[str, float]) -> dict[str, Any]:
    """Dotted-name overrides of a trial: an indexed entry sets that element of the vector (the
    rest from the base), a bare vector name every entry."""
    out: dict[str, Any] = {}
    for t in spec.tunables[law]:
        dotted, index = parse_index(t.name)
        v = float(values[t.name])
        _, _, param = split_dotted(dotted)
        if param.kind == "int":
            v = int(round(v))
        if index is None:
            out[dotted] = [v] * param.length if param.kind == "float_list" else v
        else:
            vec = list(out.get(dotted, effective_value(spec.sections, dotted)))
            vec[index] = v
            out[dotted] = vec
    return out


def trial_config(spec: TuneSpec, law: str, overrides: dict[str, Any]):
    sec = apply_overrides(spec.sections, overrides)
    sec.setdefault(COMMON, {})["duration"] = spec.duration
    return run_config_from_sections(sec, f"{spec.base} (tune {law})").with_mode(law)


def _one(task) -> dict:
    """One run of a trial: the row the objective reads (module level: a process pool runs it)."""
    cfg, law, seed, record = task
    from heli_ft_control.sim.closed_loop import run
    res = run(cfg.with_seed(seed), law, record=record)
    return {"seed": seed, "diverged": res.diverged is not None, **res.extended_metrics()}


def diverged_value(spec: TuneSpec, row: dict) -> float:
    """The value of a run that diverged (or whose metric is not finite): ``divergence_penalty``
    (grading "flat"), or (grading "time") the penalty x (2 - t/T), t its divergence time
    clipped to [0, T] and T the run's duration: from 2x the penalty for a divergence at once
    to 1x for one at the end, so that the sampler can tell a parameter set that flies longer
    from one that does not (a flat penalty gives it nothing to learn from when every trial of
    a law diverges)."""
    if spec.divergence_grading == "flat":
        return spec.divergence_penalty
    t = row.get("divergence_time")
    t = spec.duration if t is None or not math.isfinite(t) else min(max(float(t), 0.0), spec.duration)
    return spec.divergence_penalty * (2.0 - t / spec.duration)


def objective_of(spec: TuneSpec, rows: list[dict]) -> tuple[float, float | None, dict]:
    """(objective, constraint or None, facts) of a trial's rows."""
    vals = np.array([diverged_value(spec, r) if r["diverged"] or not math.isfinite(r[spec.metric]) else r[spec.metric]
                     for r in rows])
    value = float(np.median(vals) if spec.statistic == "median" else np.mean(vals))
    facts = {"diverged": int(sum(r["diverged"] for r in rows)), "runs": len(rows)}
    constraint = None
    if spec.effort_max is not None:
        effort = [math.inf if r["diverged"] else sum(r[k] for k in EFFORT) for r in rows]
        med = float(np.median(effort))
        facts["effort_median"] = med
        constraint = (med - spec.effort_max) if math.isfinite(med) else 1e300
    return value, constraint, facts


# --- the loop -------------------------------------------------------------------------------------------------

class Runner:
    """Runs the tasks of a trial in-process (jobs 1), on a persistent process pool, or on the
    workers of a Dask scheduler (as ``study --scheduler`` does); results in task order."""

    def __init__(self, jobs: int, scheduler: str | None = None) -> None:
        self.jobs = jobs
        self.pool = None
        self.client = None
        if scheduler:
            from heli_ft_control.study.runner import dask_client
            self.client = dask_client(scheduler)
        elif jobs > 1:
            from concurrent.futures import ProcessPoolExecutor
            self.pool = ProcessPoolExecutor(max_workers=jobs, initializer=ignore_sigint)

    def map(self, tasks: list) -> list[dict]:
        if self.client is not None:
            futures = self.client.map(_one, tasks, pure=False)
            try:
                return self.client.gather(futures)
            finally:
                for f in futures:
                    f.release()
        if self.pool is None:
            return [_one(t) for t in tasks]
        return list(self.pool.map(_one, tasks))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
        if self.client is not None:
            self.client.close()


def _sampler(spec: TuneSpec, i: int):
    import optuna
    constraints = None
    if spec.effort_max is not None:
        def constraints(trial):
            return (trial.user_attrs.get("constraint", 1e300),)
    return optuna.samplers.TPESampler(seed=spec.sampler_seed + i, n_startup_trials=spec.startup_trials,
                                      constraints_func=constraints)


def _complete(study) -> list:
    import optuna
    return [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]


def tune_law(spec: TuneSpec, law: str, out: Path, runner: Runner, log=print) -> dict:
    """Run the law's missing trials (until ``budget`` are complete); returns its record."""
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{(out / DB).resolve()}"
    study = optuna.create_study(study_name=law, storage=storage, direction="minimize", load_if_exists=True)
    record = spec.effort_max is not None
    t0 = time.perf_counter()
    n_runs = 0
    while True:
        done = len(_complete(study))
        if done >= spec.budget:
            break
        study.sampler = _sampler(spec, done)
        trial = study.ask()
        values = {}
        for t in spec.tunables[law]:
            values[t.name] = trial.suggest_float(t.name, t.low, t.high, log=t.log)
        cfg = trial_config(spec, law, overrides_of(spec, law, values))
        try:
            rows = runner.map([(cfg, law, s, record) for s in spec.seeds])
        except BaseException:
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            raise
        n_runs += len(rows)
        value, constraint, facts = objective_of(spec, rows)
        for k, v in facts.items():
            trial.set_user_attr(k, v)
        if constraint is not None:
            trial.set_user_attr("constraint", constraint)
        study.tell(trial, value)
        log(f"tune {law}: trial {done + 1}/{spec.budget} objective {value:.5g} ({facts['diverged']} of "
            f"{facts['runs']} runs diverged)")
    wall = time.perf_counter() - t0
    trials = _complete(study)
    feasible = [t for t in trials if spec.effort_max is None or t.user_attrs.get("constraint", 1e300) <= 0]
    best = min(feasible or trials, key=lambda t: (t.value, t.number))
    params = overrides_of(spec, law, best.params)
    doc = {"law": law, "objective": objective_doc(spec), "budget": spec.budget, "complete_trials": len(trials),
           "evaluations": len(trials) * len(spec.seeds), "tuning_seeds": [spec.seeds[0], spec.seeds[-1], len(spec.seeds)],
           "best_value": best.value, "best_trial": best.number, "feasible": bool(feasible) or spec.effort_max is None,
           "best_facts": dict(best.user_attrs), "tunables": [list(t) for t in spec.tunables[law]],
           "best_params": dict(best.params), "parameters": params}
    (out / "tuned").mkdir(exist_ok=True)
    tuned = out / "tuned" / f"{_file_name(law)}.yaml"
    tuned.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    return {**{k: doc[k] for k in ("law", "budget", "complete_trials", "evaluations", "best_value", "feasible")},
            "runs_this_call": n_runs, "wall_time_this_call": wall, "parameters": params, "tuned_file": str(tuned)}


def _file_name(law: str) -> str:
    return law.replace(":", "_").replace(".", "_")


def objective_doc(spec: TuneSpec) -> dict:
    return {"metric": spec.metric, "statistic": spec.statistic, "divergence_penalty": spec.divergence_penalty,
            "divergence_grading": spec.divergence_grading, "effort_max": spec.effort_max, "sampler": "optuna TPESampler", "sampler_seed": spec.sampler_seed,
            "startup_trials": spec.startup_trials}


def prepare_out(spec: TuneSpec, out: Path, resume: bool) -> None:
    meta = out / META
    if holds_same_record(meta, "tuning", spec.plan_hash, resume):
        return
    if (out / DB).exists() and not resume:
        raise ConfigError(f"{out}/{DB} exists; pass --resume or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    (out / "spec.yaml").write_text(spec.path.read_text())
    write_json_atomic(meta, {"name": spec.name, "plan_hash": spec.plan_hash, "spec": spec.raw,
                             "base_file": str(spec.base), "package_version": __version__, "laws": {}})


def run_tune(spec: TuneSpec, out: Path, jobs: int = 1, resume: bool = False, log=print,
             scheduler: str | None = None) -> dict:
    """Tune every law of the spec with the same budget; returns tune.json's content."""
    out = Path(out)
    prepare_out(spec, out, resume)
    meta = json.loads((out / META).read_text())
    log(f"tune {spec.name}: {len(spec.laws)} law(s) x budget {spec.budget} trials x {len(spec.seeds)} tuning seeds "
        f"= {len(spec.laws) * spec.budget * len(spec.seeds)} runs of {spec.duration:g} s, on "
        + (f"Dask scheduler {scheduler}" if scheduler else f"{jobs} process(es)"))
    runner = Runner(jobs, scheduler)
    try:
        for law in spec.laws:
            rec = tune_law(spec, law, out, runner, log)
            prev = meta["laws"].get(law, {})
            rec["wall_time"] = prev.get("wall_time", 0.0) + rec.pop("wall_time_this_call")
            rec["runs"] = prev.get("runs", 0) + rec.pop("runs_this_call")
            meta["laws"][law] = rec
            meta["objective"] = objective_doc(spec)
            write_json_atomic(out / META, meta)
    finally:
        runner.close()
    return meta


def _seed_spec(seeds) -> str | list[int]:
    """A seed set as a spec writes it: "A:B" for a contiguous one (a range, as parse_seed_set
    gives "A:B"), else the list of its seeds."""
    seeds = list(seeds)
    if seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}:{seeds[-1] + 1}"
    return [int(s) for s in seeds]


def heldout_spec(spec: TuneSpec, out: Path) -> Path | None:
    """The held-out study of the tuned registered laws (``heldout.yaml`` in ``out``), or None."""
    if spec.heldout_seeds is None:
        return None
    laws = [law for law in spec.laws if law in MODES]
    doc = {"name": f"{spec.name}_heldout", "base": str(spec.base), "duration": spec.heldout_duration,
           "controllers": laws, "seeds": {"heldout": _seed_spec(spec.heldout_seeds)},
           "law_params": {law: str((out / "tuned" / f"{_file_name(law)}.yaml").resolve()) for law in laws},
           "statistics": {"compare": ["norm_itae"], "primary": "norm_itae"}}
    path = out / "heldout.yaml"
    path.write_text(yaml.safe_dump(copy.deepcopy(doc), sort_keys=False))
    return path
