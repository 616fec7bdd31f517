"""Speed of evaluate: messages per second read, and the three-controller comparison.

python benchmarks/bench_evaluate.py [BAG_BATCH]
Without an argument, records the three 30 s runs first (sil --controller all), then times
`evaluate` on them (tables, observer accuracy and every figure), best of 3.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from heli_ft_control.bag.read import read_run
from heli_ft_control.ros.domain import graph_environment, lease_domain


def main() -> None:
    if len(sys.argv) > 1:
        batch = Path(sys.argv[1]).resolve()
    else:
        out = Path(tempfile.mkdtemp(prefix="heli-bench-eval-"))
        with lease_domain() as lease:
            subprocess.run([sys.executable, "-m", "heli_ft_control.cli.sil", "--controller", "all", "--out", str(out),
                            "--progress", "never"], env=graph_environment(lease.domain_id), check=True,
                           stdout=subprocess.DEVNULL)
        batch = (out / "latest").resolve()
    bags = [batch / m for m in ("ft_do", "ft", "bs")]
    t0 = time.perf_counter()
    run = read_run(bags[0])
    t_read = time.perf_counter() - t0
    n = sum(v for k, v in run.counts.items() if k != "/clock")
    print(f"one 30 s bag: {n} messages decoded in {t_read:.2f} s = {n / t_read:.0f} msg/s "
          f"(the {run.counts.get('/clock', 0)} /clock messages are not read)")
    walls = []
    for i in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "heli_ft_control.cli.evaluate", *map(str, bags), "--out",
                        str(batch / f"bench-eval-{i}")], check=True, stdout=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t0)
    print(f"evaluate, three-controller comparison with all figures: {min(walls):.2f} s wall (best of 3; "
          f"runs {', '.join(f'{w:.2f}' for w in walls)} s)")


if __name__ == "__main__":
    main()
