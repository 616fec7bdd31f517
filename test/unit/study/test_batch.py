"""The batch commands' shared run (heli_ft_control/study/batch.py): exit 2 with one line on
bad input, 130 on Ctrl-C with what is on disk and where to continue, for each command's
wording."""
from __future__ import annotations

import argparse

import pytest

from heli_ft_control.errors import ConfigError
from heli_ft_control.study.batch import run_batch

ARGS = argparse.Namespace(jobs=1, force=False, scheduler=None)


def _interrupt(out: str | None, writing: bool = False):
    def body(args, batch, jobs):
        assert jobs == 1
        if out is not None:
            batch.output(out, "unused")
        batch.writing = writing
        raise KeyboardInterrupt
    return body


@pytest.mark.parametrize("prog, kwargs, out, writing, said", [
    ("benchmark", {}, "o", False, "interrupted; finished runs are on disk in o/runs; continue with --resume"),
    ("benchmark", {}, None, False, "interrupted; finished runs are on disk; continue with --resume"),
    ("tune", {"stored": "complete trials are stored", "sub": ""}, "o", False,
     "interrupted; complete trials are stored in o; continue with --resume"),
    ("study", {}, "o", True, "interrupted while writing the tables and figures; every run is on disk in o/runs; "
     "write them with --resume (no run is repeated)"),
])
def test_an_interrupt_says_what_is_on_disk_and_exits_130(capsys, prog, kwargs, out, writing, said):
    assert run_batch(prog, ARGS, _interrupt(out, writing), **kwargs) == 130
    assert capsys.readouterr().err == f"\n{prog}: {said}\n"


def test_bad_input_exits_2_with_one_line_and_the_default_folder(capsys, tmp_path):
    def body(args, batch, jobs):
        assert str(batch.output(None, "name")) == "studies/out/name"
        raise ConfigError("no such spec")
    assert run_batch("study", ARGS, body) == 2
    assert capsys.readouterr().err == "study: error: no such spec\n"
