"""Write the Table 2 metrics of seeds A..B-1 for every controller as a JSON fixture.

python tools/make_reference_metrics.py [--seeds 0:20] [--out test/data/reference_metrics.json]

Uses only ``heli_ft_control.config.load_run_config`` and
``heli_ft_control.sim.closed_loop.run``, which every implementation since the layer
split (commit 87b675a) provides, so it can be run on an old checkout to record that
implementation's results (``PYTHONPATH=<old checkout> python tools/make_reference_metrics.py``).
test/test_reference_metrics.py compares the current implementation with the stored file.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from heli_ft_control.config import load_run_config
from heli_ft_control.sim.closed_loop import run

MODES = ("ft_do", "ft", "bs")


def _one(task):
    config, seed, mode = task
    res = run(load_run_config(config).with_seed(seed), mode, record=False)
    d = res.diverged
    return seed, mode, {"metrics": res.metrics, "steps": len(res.t),
                        "diverged": None if d is None else {"time": d.time, "reason": d.reason}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0:20", help="A:B, seeds A..B-1")
    ap.add_argument("--config", default=None, help="parameter file (default: config/scenario.yaml)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="test/data/reference_metrics.json")
    ap.add_argument("--commit", default=None, help="commit of the implementation (default: git rev-parse HEAD of it)")
    args = ap.parse_args()
    a, b = (int(x) for x in args.seeds.split(":"))
    tasks = [(args.config, s, m) for s in range(a, b) for m in MODES]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(_one, tasks))
    import heli_ft_control
    src = Path(heli_ft_control.__file__).resolve().parent.parent
    commit = args.commit
    try:
        commit = commit or subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True,
                                          text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    doc = {"what": "Table 2 metrics (heli_ft_control.metrics) per seed and controller",
           "implementation_commit": commit,
           "config": f"config/{Path(args.config).name}" if args.config else "config/scenario.yaml",
           "runs": {f"{seed}/{mode}": r for seed, mode, r in rows}}
    Path(args.out).write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(rows)} runs to {args.out} (implementation {commit[:12]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
