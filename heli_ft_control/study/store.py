"""The study folder and its resume store: study.json (what study it holds), one fsync'd
``runs/<key>.json`` per finished run, written atomically, read back on ``--resume``."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from heli_ft_control import __version__
from heli_ft_control.errors import ConfigError
from heli_ft_control.param_files import read_text
from heli_ft_control.study.spec import Study

RUNS_DIR = "runs"
STUDY_FILE = "study.json"


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_json_atomic(path: Path, doc: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(doc, f, allow_nan=True, default=str)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def save_run(out: Path, key: str, row: dict) -> None:
    wall = row.pop("_wall_time", None)
    write_json_atomic(out / RUNS_DIR / f"{key}.json", {"key": key, "row": row, "wall_time": wall})


def load_runs(out: Path, keys: set[str]) -> dict[str, dict]:
    """Rows of the runs already on disk (only finished, fully written files count)."""
    done = {}
    d = out / RUNS_DIR
    if not d.is_dir():
        return done
    for f in d.iterdir():
        if f.suffix == ".tmp" or f.name.endswith(".json.tmp"):
            f.unlink(missing_ok=True)
            continue
        if f.suffix != ".json" or f.stem not in keys:
            continue
        try:
            doc = json.loads(f.read_text())
            done[f.stem] = doc["row"]
        except (ValueError, KeyError, OSError):
            f.unlink(missing_ok=True)   # not a complete run: run it again
    return done


def git_commit() -> str:
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, cwd=here)
        if head.returncode != 0:
            return ""
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, timeout=5, cwd=here)
        return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def holds_same_record(record: Path, kind: str, plan_hash: str, resume: bool) -> bool:
    """Whether the output folder of ``record`` (study.json, tune.json) already holds this very
    ``kind`` ("study", "tuning") with --resume: True; False if there is no record; a
    ConfigError if it holds another one, or this one without --resume."""
    if not record.exists():
        return False
    out = record.parent
    try:
        meta = json.loads(read_text(record, f"{kind} record"))
    except ValueError:
        raise ConfigError(f"{out}/{record.name} is not a {kind} record (not JSON); choose another --out") from None
    if not resume:
        raise ConfigError(f"{out} already holds a {kind} ({meta.get('name')}); pass --resume to continue it "
                          "or choose another --out")
    if meta.get("plan_hash") != plan_hash:
        raise ConfigError(f"{out} holds a different {kind} (spec, base parameter file or package version "
                          "changed); --resume needs the same spec")
    return True


def prepare_out(study: Study, out: Path, resume: bool) -> None:
    """Create the study folder or check that it holds this very study (--resume)."""
    meta_path = out / STUDY_FILE
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file, not a folder")
    if holds_same_record(meta_path, "study", study.plan_hash, resume):
        return
    if (out / RUNS_DIR).is_dir() and any((out / RUNS_DIR).iterdir()) and not resume:
        raise ConfigError(f"{out}/{RUNS_DIR} is not empty; pass --resume or choose another --out")
    if out.is_dir() and any(f.name != RUNS_DIR for f in out.iterdir()):
        # a folder of the user's: its spec.yaml, summary.md, ... would be overwritten
        raise ConfigError(f"--out {out} is a folder that holds other files and no study; choose a new or empty folder")
    try:
        (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create the study folder: {exc.strerror or exc}") from None
    (out / "spec.yaml").write_text(study.path.read_text())
    (out / "base.yaml").write_text(study.base_text)
    write_json_atomic(meta_path, {
        "name": study.name, "spec_file": str(study.path), "spec": study.raw, "base_file": str(study.base),
        "base_sha256": hashlib.sha256(study.base_text.encode()).hexdigest(), "plan_hash": study.plan_hash,
        "package_version": __version__, "git_commit": git_commit() or "unknown",
        "python": sys.version.split()[0], "runs": len(study.points), "cells": len(study.cells),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    })
