"""Bad input as a new user gives it: one line naming the problem, exit 2, nothing half done.

Each tool's ``main`` runs in this process (inprocess.run_main: an exception escaping it
fails the test with its traceback, as a traceback on the tool's stderr would); the last
test runs the executables as processes and checks that stderr holds no traceback. Every
case is one of issue 27's findings.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from heli_ft_control.cli.bag_recover import main as bag_recover_main
from heli_ft_control.cli.evaluate import main as evaluate_main
from heli_ft_control.cli.replay import main as replay_main
from heli_ft_control.cli.sil import _main as sil_main
from heli_ft_control.cli.simulate import main as simulate_main
from heli_ft_control.cli.study import main as study_main
from heli_ft_control.config import load_run_config
from heli_ft_control.param_files import read_param_file, write_param_file

from inprocess import run_main
from support.paths import REPO as REPO_ROOT
from support.paths import SUPPORT

HERE = SUPPORT             # the helper modules (plugins) tests import by name
REPO = REPO_ROOT
SCENARIO = REPO / "config" / "scenario.yaml"


def _one_line_error(res, *words, code=2):
    assert res.returncode == code, (res.returncode, res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert lines and "error" in lines[-1] and "Traceback" not in res.stderr, res.stderr
    for w in words:
        assert w in res.stderr, (w, res.stderr)


@pytest.fixture
def files(tmp_path):
    d = tmp_path / "a_dir"
    d.mkdir()
    latin = tmp_path / "latin1.yaml"
    latin.write_bytes(b"/**:\n  ros__parameters:\n    seed: 0 # \xe9\xff\n")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    cut = tmp_path / "cut.yaml"
    cut.write_text(SCENARIO.read_text().split("    smooth_switch")[0])       # ends with "ros__parameters:"
    return {"dir": d, "latin": latin, "empty": empty, "cut": cut, "tmp": tmp_path}


# --------------------------------------------------------------------------- parameter files
def test_parameter_files_that_are_not_files_or_not_text_or_empty_are_refused(files):
    for key, words in (("dir", ["is a directory"]), ("latin", ["not UTF-8"]), ("empty", ["is empty"]),
                       ("cut", ["reference.ros__parameters' is empty", "cut off"])):
        res = run_main(simulate_main, ["--config", str(files[key]), "--controller", "ft"])
        _one_line_error(res, str(files[key]), *words)
        res = run_main(sil_main, ["--config", str(files[key])])
        _one_line_error(res, *words)


def test_yaml_exponent_floats_are_numbers_as_for_rcl(tmp_path):
    f = tmp_path / "e.yaml"
    f.write_text("/**:\n  ros__parameters:\n    duration: 1e0\nplant:\n  ros__parameters:\n    guard_position: 1e3\n")
    cfg = load_run_config(f)
    assert cfg.duration == 1.0 and cfg.plant.guard_position == 1000.0


def test_written_parameter_files_quote_labels_rcl_would_read_as_numbers(tmp_path):
    out = tmp_path / "p.yaml"
    write_param_file(read_param_file(SCENARIO), {"recorder": {"run_id": "nan", "controller_mode": "1e3"},
                                                  "controller": {"plugin": "inf"}}, out)
    text = out.read_text()
    assert 'run_id: "nan"' in text and 'controller_mode: "1e3"' in text and 'plugin: "inf"' in text
    assert read_param_file(out)["recorder"]["run_id"] == "nan"


# --------------------------------------------------------------------------- simulate
def test_simulate_refuses_bad_numbers_before_any_run(files):
    _one_line_error(run_main(simulate_main, ["--seeds=-3:2"]), "--seeds")
    _one_line_error(run_main(simulate_main, ["--duration", "1e9", "--controller", "ft"]), "duration", "3600")
    _one_line_error(run_main(simulate_main, ["--seeds", "0:100000000", "--controller", "ft"]),
                    "100000000 runs", "--force")
    for bad in (str(files["tmp"] / "no" / "such" / "out.json"), str(files["dir"])):
        res = run_main(simulate_main, ["--controller", "ft", "--duration", "0.5", "--json", bad])
        _one_line_error(res, "--json")
        assert "run(s)" not in res.stdout                       # refused before the first run


def test_simulate_caps_jobs_at_the_cores_unless_forced():
    res = run_main(simulate_main, ["--controller", "ft", "--seeds", "0:2", "--duration", "0.5", "--jobs", "500"])
    assert res.returncode == 0, res.stderr
    assert "--jobs 500 lowered to the" in res.stderr and "--force keeps 500" in res.stderr
    assert "simulate: 2 run(s) of 0.5 s" in res.stderr and "estimated wall time" in res.stderr


def test_simulate_does_not_judge_the_ordering_of_diverged_runs(tmp_path):
    """Seed 100 with a +-0.2 rad cyclic limit: all three diverge, at different times."""
    cfg = tmp_path / "lim.yaml"
    cfg.write_text(SCENARIO.read_text().replace("    k_yaw: [20.0, 50.0]",
                                                "    k_yaw: [20.0, 50.0]\n    command_limit: [10.0, 0.2, 0.2, 10.0]"))
    res = run_main(simulate_main, ["--config", str(cfg), "--seed", "100"])
    assert res.returncode == 1
    assert all(f"{m}" in res.stdout for m in ("FT+DO", "FT", "BS")) and "DIVERGED at" in res.stdout
    assert "paper ordering FT+DO < FT < BS (mean |e|): not compared" in res.stdout and "holds" not in res.stdout
    many = run_main(simulate_main, ["--config", str(cfg), "--seeds", "100:102", "--controller", "ft"])
    assert many.returncode == 1 and "diverged in 2 of 2 runs" in many.stdout   # the same exit as one run


# --------------------------------------------------------------------------- study
def _spec(tmp: Path, body: str, name: str = "s.yaml") -> Path:
    f = tmp / name
    f.write_text(f"base: {SCENARIO}\nduration: 1.0\n" + body)
    return f


def test_study_refuses_unreadable_specs_and_bases(files):
    tmp = files["tmp"]
    _one_line_error(run_main(study_main, [str(files["dir"])]), "study spec", "is a directory")
    _one_line_error(run_main(study_main, [str(files["latin"])]), "study spec", "not UTF-8")
    for key in ("dir", "latin", "empty"):
        spec = tmp / f"b_{key}.yaml"
        spec.write_text(f"base: {files[key]}\nseeds: {{a: 0}}\n")
        _one_line_error(run_main(study_main, [str(spec), "--out", str(tmp / "o")]), "key 'base'")
    assert not (tmp / "o").exists()


def test_study_refuses_plans_too_large_before_building_them(tmp_path):
    seeds = _spec(tmp_path, "seeds: {a: '0:100000000'}\n")
    _one_line_error(run_main(study_main, [str(seeds), "--out", str(tmp_path / "o")]), "runs", "--force")
    grid = _spec(tmp_path, "seeds: {a: '0:10'}\nsweep:\n  grid:\n"
                 + "".join(f"    {n}: [{', '.join(str(0.001 * (i + 1)) for i in range(100))}]\n"
                           for n in ("plant.servo_lag", "plant.wind.sigma", "plant.uncertainty")), "g.yaml")
    _one_line_error(run_main(study_main, [str(grid), "--out", str(tmp_path / "o")]), "30000000 runs")
    assert not (tmp_path / "o").exists()


def test_study_refuses_duplicate_cells_and_plugin_sweeps(tmp_path):
    dup = _spec(tmp_path, "seeds: {a: 0}\nsweep:\n  points:\n    - {plant.servo_lag: 0.01}\n"
                "    - {plant.servo_lag: 0.02}\n    - {plant.servo_lag: 0.01}\n")
    _one_line_error(run_main(study_main, [str(dup)]), "cells 0 and 2 are the same")
    twice = _spec(tmp_path, "seeds: {a: 0}\nsweep:\n  grid:\n    plant.servo_lag: [0.01, 0.01]\n", "t.yaml")
    _one_line_error(run_main(study_main, [str(twice)]), "listed twice")
    plug = _spec(tmp_path, "seeds: {a: 0}\nsweep:\n  grid:\n    controller.plugin: ['plugin_example:Hover']\n", "p.yaml")
    _one_line_error(run_main(study_main, [str(plug)]), "'controller.plugin' cannot be swept", "'controllers'")


def test_study_out_never_overwrites_a_folder_that_is_not_a_study(tmp_path):
    spec = _spec(tmp_path, "controllers: [ft]\nseeds: {a: 0}\n")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "spec.yaml").write_text("my own notes\n")
    (mine / "summary.md").write_text("my summary\n")
    _one_line_error(run_main(study_main, [str(spec), "--out", str(mine)]), "holds other files and no study")
    assert (mine / "spec.yaml").read_text() == "my own notes\n" and (mine / "summary.md").read_text() == "my summary\n"
    afile = tmp_path / "afile"
    afile.write_text("x")
    _one_line_error(run_main(study_main, [str(spec), "--out", str(afile)]), "is a file")


def test_study_refuses_a_malformed_scheduler_and_caps_jobs(tmp_path):
    spec = _spec(tmp_path, "controllers: [ft]\nseeds: {a: 0}\n")
    for bad in ("localhost:8786", "tcp://", "tcp://host:99999", "http://x y"):
        _one_line_error(run_main(study_main, [str(spec), "--scheduler", bad]), "--scheduler")
    res = run_main(study_main, [str(spec), "--out", str(tmp_path / "o"), "--jobs", "500", "--no-figures"])
    assert res.returncode == 0, res.stderr
    assert "--jobs 500 lowered" in res.stderr and "study s: 1 run(s)" in res.stderr


# --------------------------------------------------------------------------- sil (nothing starts)
def test_sil_refuses_out_of_range_values_before_making_a_batch(tmp_path):
    for args, words in ((["--duration", "3601"], ["3600"]), (["--timeout", "0.01"], ["command_timeout"]),
                        (["--node-command", "controller=/no/such/binary"], ["not an executable"]),
                        (["--controller", "nope"], ["'nope'"])):
        _one_line_error(run_main(sil_main, ["--out", str(tmp_path / "bags")] + args), *words)
    assert not (tmp_path / "bags").exists()                      # no half-made batch, no 'latest'
    afile = tmp_path / "afile"
    afile.write_text("x")
    _one_line_error(run_main(sil_main, ["--out", str(afile)]), "is a file")


# --------------------------------------------------------------------------- evaluate, replay, bag-recover
def test_evaluate_and_replay_refuse_nonsense_numbers(tmp_path):
    for args in (["--band-force", "nan"], ["--band-force", "-1"], ["--band-moment", "inf"], ["--jobs", "0"]):
        _one_line_error(run_main(evaluate_main, [str(tmp_path)] + args), args[0])
    for args in (["--delay", "-1"], ["--start-offset", "nan"], ["--params-file", str(SCENARIO)],
                 ["--remap", "/heli/state:=/bad name"], ["--remap", "/heli/state:=/9x"]):
        _one_line_error(run_main(replay_main, [str(tmp_path)] + args), args[0])


def test_bag_recover_does_not_trust_an_empty_folder_or_garbage_metadata(tmp_path):
    from synth_bag import synthetic_bag
    empty = tmp_path / "empty"
    empty.mkdir()
    _one_line_error(run_main(bag_recover_main, [str(empty)]), "no .mcap file")
    bag = synthetic_bag(tmp_path / "run", steps=50)
    ok = run_main(bag_recover_main, [str(bag)])
    assert ok.returncode == 0 and "closed and valid already" in ok.stdout
    (bag / "metadata.yaml").write_text("garbage: [\n")
    res = run_main(bag_recover_main, [str(bag)])
    assert res.returncode == 0 and "metadata.yaml is not rosbag2 metadata" in res.stderr, res.stderr
    assert (tmp_path / "run-recovered" / "metadata.yaml").is_file()
    lone = tmp_path / "lone"
    lone.mkdir()
    (lone / "x.mcap").write_bytes(next(bag.glob("*.mcap")).read_bytes()[:-200])       # torn end
    res = run_main(bag_recover_main, [str(lone / "x.mcap")])
    assert res.returncode == 0, res.stderr
    assert (lone / "x-recovered" / "metadata.yaml").is_file()                        # beside the file


# --------------------------------------------------------------------------- as processes
@pytest.mark.slow
def test_the_executables_print_one_line_not_a_traceback(files, tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), str(REPO), os.environ.get("PYTHONPATH", "")]))
    (tmp_path / "synerr.py").write_text("def broken(:\n")
    env["PYTHONPATH"] = str(tmp_path) + os.pathsep + env["PYTHONPATH"]
    cases = [("simulate", ["--config", str(files["dir"])]), ("simulate", ["--seeds=-3:2"]),
             ("simulate", ["--controller", "synerr:X"]), ("study", [str(files["latin"])]),
             ("bag_recover", [str(files["dir"])]), ("sil", ["--duration", "3601", "--out", str(tmp_path / "b")])]
    for tool, args in cases:
        res = subprocess.run([sys.executable, "-m", f"heli_ft_control.cli.{tool}"] + args, env=env,
                             capture_output=True, text=True, timeout=120)
        _one_line_error(res)
    assert json.dumps(cases)
