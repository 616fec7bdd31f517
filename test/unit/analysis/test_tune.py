"""``tune``: the same budget per law, a known optimum found, resume after SIGINT to the same result."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from signals import default_sigint

from heli_ft_control.analysis.tune import heldout_spec, objective_of, overrides_of, run_tune
from heli_ft_control.analysis.tune_spec import load_tune_spec
from heli_ft_control.errors import ConfigError
from heli_ft_control.study.spec import load_spec

pytestmark = pytest.mark.study
HERE = Path(__file__).resolve().parents[2] / "support"      # tune_toy.py

# hover without uncertainty or wind: the toy's error is smallest at k_1 = 3 (test/tune_toy.py)
BASE = """/**:
  ros__parameters:
    duration: 3.0
plant:
  ros__parameters:
    servo_lag: 0.01
    uncertainty: 0.0
    wind:
      enabled: false
"""


def _spec(tmp: Path, **changes) -> Path:
    (tmp / "base.yaml").write_text(BASE)
    doc = {"name": "toy", "base": "base.yaml", "laws": ["tune_toy:BiasedFt"], "seeds": "0:2", "budget": 24,
           "sampler": {"seed": 3, "startup_trials": 8}}
    doc.update(changes)
    path = tmp / "toy.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture
def toy_path(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))


def test_tuner_finds_the_known_optimum_of_a_toy_plugin(tmp_path, toy_path):
    spec = load_tune_spec(_spec(tmp_path))
    meta = run_tune(spec, tmp_path / "out", log=lambda *_: None)
    rec = meta["laws"]["tune_toy:BiasedFt"]
    assert rec["complete_trials"] == 24 and rec["evaluations"] == 48 and rec["budget"] == 24
    tuned = yaml.safe_load((tmp_path / "out" / "tuned" / "tune_toy_BiasedFt.yaml").read_text())
    k1 = tuned["best_params"]["controller.k[0]"]
    assert abs(k1 - 3.0) < 0.15, k1
    assert tuned["parameters"]["controller.k"] == [k1, 5.0, 20.0, 50.0]    # the other entries from the base
    assert tuned["objective"]["metric"] == "norm_itae" and tuned["objective"]["sampler"] == "optuna TPESampler"
    # the same budget again: nothing more runs
    again = run_tune(spec, tmp_path / "out", resume=True, log=lambda *_: None)
    assert again["laws"]["tune_toy:BiasedFt"]["complete_trials"] == 24
    with pytest.raises(ConfigError, match="--resume"):
        run_tune(spec, tmp_path / "out", log=lambda *_: None)


def test_every_builtin_law_declares_tunables_the_schema_accepts(tmp_path, repo):
    spec = load_tune_spec(_spec(tmp_path, base=str(repo / "config" / "scenario.yaml"),
                                laws=["ft_do", "ft", "bs", "bs_do", "ft_eso", "bs_eso", "pid", "lqr"]))
    for law, tunables in spec.tunables.items():
        assert tunables, law
        mid = {t.name: (t.low * t.high) ** 0.5 if t.log else (t.low + t.high) / 2 for t in tunables}
        assert overrides_of(spec, law, mid)


@pytest.mark.parametrize("change, message", [
    ({"budget": 0}, "key 'budget'"), ({"laws": ["lqg"]}, "key 'laws'"),
    ({"objective": {"metric": "nope"}}, "key 'objective.metric'"),
    ({"parameters": {"tune_toy:BiasedFt": [{"name": "controller.k[9]", "low": 1, "high": 2}]}}, "has no entry 9"),
    ({"parameters": {"tune_toy:BiasedFt": [{"name": "controller.k[0]", "low": -1, "high": 2, "log": True}]}},
     "log-scale range"),
    ({"heldout": {"seeds": "1:3"}}, "overlap"), ({"budgett": 3}, "unknown key"),
    ({"objective": {"divergence_grading": "linear"}}, "key 'objective.divergence_grading'")])
def test_bad_tune_spec_is_one_clear_error(tmp_path, toy_path, change, message):
    with pytest.raises(ConfigError, match=message):
        load_tune_spec(_spec(tmp_path, **change))


def test_a_divergence_counts_its_penalty_flat_or_graded_by_when(tmp_path, toy_path):
    # flat: every divergence the penalty; time: 2x the penalty at t = 0 down to 1x at the end,
    # so that a law whose every trial diverges still shows the sampler which flew longer
    rows = [{"diverged": False, "norm_itae": 4.0, "divergence_time": None},
            {"diverged": True, "norm_itae": 9.0, "divergence_time": 0.75},
            {"diverged": True, "norm_itae": float("nan"), "divergence_time": 3.0}]
    flat = load_tune_spec(_spec(tmp_path, objective={"statistic": "mean", "divergence_penalty": 100.0}))
    assert objective_of(flat, rows)[0] == pytest.approx((4.0 + 100.0 + 100.0) / 3)
    graded = load_tune_spec(_spec(tmp_path, objective={"statistic": "mean", "divergence_penalty": 100.0,
                                                        "divergence_grading": "time"}))
    assert graded.duration == 3.0
    assert objective_of(graded, rows)[0] == pytest.approx((4.0 + 100.0 * (2 - 0.25) + 100.0 * 1.0) / 3)
    assert objective_of(graded, rows[:2])[2] == {"diverged": 1, "runs": 2}


@pytest.mark.parametrize("held, seeds", [("10:14", [10, 11, 12, 13]), ([10, 12, 15], [10, 12, 15])])
def test_the_held_out_study_spec_names_the_held_out_seeds(tmp_path, held, seeds):
    # tune writes heldout.yaml for `study`: a contiguous set (parsed as a range) and a list both
    spec = load_tune_spec(_spec(tmp_path, laws=["ft", "bs"], heldout={"seeds": held}))
    (tmp_path / "tuned").mkdir()
    for law in ("ft", "bs"):
        (tmp_path / "tuned" / f"{law}.yaml").write_text("law: %s\nparameters: {}\n" % law)
    study = load_spec(heldout_spec(spec, tmp_path))
    assert list(study.seed_sets["heldout"]) == seeds
    assert study.controllers == ["ft", "bs"] and set(study.law_params) == {"ft", "bs"}


def _cli(args, env, **kw):
    return subprocess.Popen([sys.executable, "-m", "heli_ft_control.cli.tune", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint, **kw)


@pytest.mark.slow
def test_a_tuning_interrupted_by_sigint_resumes_to_the_same_result(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    spec = _spec(tmp_path, budget=16)
    whole = _cli([str(spec), "--out", str(tmp_path / "whole")], env)
    out, err = whole.communicate(timeout=600)
    assert whole.returncode == 0, out + err
    # a SIGINT mid-tuning at a known point: the toy signals its own process at the 13th run,
    # the first of trial 7 (2 runs per trial, one process), so 6 trials are complete
    part = _cli([str(spec), "--out", str(tmp_path / "part")], {**env, "TUNE_TOY_SIGINT_AT": "13"})
    db = tmp_path / "part" / "tune.db"
    import sqlite3
    out, err = part.communicate(timeout=600)
    assert part.returncode == 130, out + err
    assert "--resume" in err
    with sqlite3.connect(db) as con:
        n = con.execute("select count(*) from trials where state = 'COMPLETE'").fetchone()[0]
    assert n == 6, n
    res = _cli([str(spec), "--out", str(tmp_path / "part"), "--resume"], env)
    out, err = res.communicate(timeout=600)
    assert res.returncode == 0, out + err
    a = yaml.safe_load((tmp_path / "whole" / "tuned" / "tune_toy_BiasedFt.yaml").read_text())
    b = yaml.safe_load((tmp_path / "part" / "tuned" / "tune_toy_BiasedFt.yaml").read_text())
    assert a["best_params"] == b["best_params"] and a["best_value"] == b["best_value"]
    assert a["complete_trials"] == b["complete_trials"] == 16
    assert json.loads((tmp_path / "part" / "tune.json").read_text())["laws"]["tune_toy:BiasedFt"]["budget"] == 16
    bad = _cli([str(tmp_path / "missing.yaml")], env)
    out, err = bad.communicate(timeout=120)
    assert bad.returncode == 2 and err.strip().count("\n") == 0 and "does not exist" in err


@pytest.mark.slow
def test_a_tuning_on_a_dask_cluster_gives_the_local_result(tmp_path):
    """The trials' runs on two Dask workers (a scheduler on loopback, started and stopped here)
    give the tuning the local processes give: the same trials, values and tuned file."""
    from dask.distributed import LocalCluster
    spec = load_tune_spec(_spec(tmp_path, laws=["bs"], budget=4, sampler={"seed": 1, "startup_trials": 2}))
    local = run_tune(spec, tmp_path / "local", log=lambda *_: None)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, worker_dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        dask = run_tune(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, log=lambda *_: None)
    assert dask["laws"]["bs"]["best_value"] == local["laws"]["bs"]["best_value"]
    assert dask["laws"]["bs"]["evaluations"] == local["laws"]["bs"]["evaluations"] == 8
    assert ((tmp_path / "dask" / "tuned" / "bs.yaml").read_text() == (tmp_path / "local" / "tuned" / "bs.yaml").read_text())
