"""Start-up of the command line (``make bench``): wall and CPU time of ``beamtrack --help`` and
``beamtrack scenario validate FILE`` (fig6.toml) in fresh processes, the minimum and the median of
:data:`RUNS` runs each (the machine may be shared: the minimum is the least disturbed run, the CPU
time the least load-dependent figure), and the import time of ``cli.main`` that
``python -X importtime`` reports. Targets: 0.3 s for the help, 0.5 s for a validation. Writes
results/bench/cli_startup.csv."""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd

from ..conftest import REPO, SCENARIOS

OUT = Path(os.environ.get("BEAMTRACK_RESULTS", "results")) / "bench"
RUNS = 15
BEAMTRACK = Path(sys.executable).with_name("beamtrack")

COMMANDS = {
    "beamtrack --help": ["--help"],
    "beamtrack scenario validate fig6.toml": ["scenario", "validate", str(SCENARIOS / "fig6.toml")],
}


def timed_run(args: list[str]) -> tuple[float, float]:
    """``(wall s, CPU s)`` of one ``beamtrack ARGS`` in a fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([str(BEAMTRACK), *args], cwd=REPO, capture_output=True, check=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def import_time() -> float:
    """Cumulative import time (s) of ``cli.main`` by ``python -X importtime``."""
    err = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import cli.main"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stderr
    line = next(ln for ln in err.splitlines() if ln.rstrip().endswith("| cli.main"))
    return int(line.split("|")[1]) / 1e6


def test_bench_cli_startup() -> None:
    rows: list[dict[str, Any]] = []
    for name, args in COMMANDS.items():
        timed_run(args)  # the first run may pay for cold files
        runs = [timed_run(args) for _ in range(RUNS)]
        walls, cpus = [w for w, _ in runs], [c for _, c in runs]
        rows.append(
            {
                "command": name,
                "runs": RUNS,
                "wall_min_s": min(walls),
                "wall_median_s": statistics.median(walls),
                "cpu_min_s": min(cpus),
                "cpu_median_s": statistics.median(cpus),
            }
        )
    imports = [import_time() for _ in range(5)]
    rows.append(
        {
            "command": "python -X importtime -c 'import cli.main'",
            "runs": len(imports),
            "wall_min_s": min(imports),
            "wall_median_s": statistics.median(imports),
        }
    )
    df = pd.DataFrame(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "cli_startup.csv", index=False)
    print(f"\n{df.to_string(index=False)}\nload average: {os.getloadavg()}")
