"""Example 2's default run: its wall time, beyond Python, numpy and scipy, and its parts.

Run: ``python studies/bench_valve.py [--repeat 5] [--out DIR]``: prints the table; with
``--out`` also writes ``DIR/bench_valve.md`` (the committed one is in ``studies/results``).
The goal: the whole default run, FE included, under 2 s.

Commands, each a fresh interpreter, run in turn (A B C A B C …) so that a drifting machine
moves them together, each reported as the median wall time of ``repeat`` runs:

* **baseline**: ``python -c "import numpy, scipy.sparse, scipy.linalg, scipy.sparse.linalg"``;
* **default run**: ``python -m lcpfric run valve`` (build, two lift cycles, the tables);
* **with the report**: ``python -m lcpfric run valve --out DIR`` (and its three figures).

Then, in one fresh interpreter, the default run's parts (``time.perf_counter``): imports,
FE build (meshes, assembly, condensation), the history, the tables.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile

from benchtools import BASELINE, in_turn, out_option, report

PARTS = """
import json, time
t0 = time.perf_counter()
from lcpfric.scenes.valve import run, valve_cotter
from lcpfric.scenes.valve_report import cycle_rows, event_rows, increment_rows
from lcpfric.scenes.valve_paper import observations
t1 = time.perf_counter()
scene = valve_cotter()
t2 = time.perf_counter()
result = run(scene)
t3 = time.perf_counter()
observations(result), increment_rows(result), cycle_rows(result), event_rows(result)
t4 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "FE build": t2 - t1, "history": t3 - t2,
                  "of which solves": result.time, "tables": t4 - t3,
                  "steps": len(result.path.steps)}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each (default: 5)")
    out_option(ap)
    args = ap.parse_args(argv)
    py = sys.executable
    with tempfile.TemporaryDirectory() as out:
        cmds = {"baseline": [py, "-c", BASELINE],
                "default run": [py, "-m", "lcpfric", "run", "valve"],
                "with the report": [py, "-m", "lcpfric", "run", "valve", "--out", out]}
        times = in_turn(cmds, args.repeat)
    parts = [json.loads(subprocess.run([py, "-c", PARTS], check=True, capture_output=True,
                                       text=True).stdout) for _ in range(args.repeat)]
    med = {name: statistics.median(t) for name, t in times.items()}
    base = med["baseline"]
    rows = [f"| {name} | {med[name]:.2f} | {min(t):.2f} … {max(t):.2f} | "
            f"{med[name] - base:+.2f} |" for name, t in times.items()]
    prow = [f"| {k} | {statistics.median(p[k] for p in parts):.3f} |" for k in parts[0]
            if k != "steps"]
    verdict = "meets" if med["default run"] < 2.0 else "misses"
    text = "\n".join([
        "# Example 2's default run", "",
        f"`python studies/bench_valve.py --repeat {args.repeat}` on {platform.machine()}, "
        f"Python {platform.python_version()}; wall seconds, the median of {args.repeat} runs "
        "of each, run in turn.", "",
        "| command | median | min … max | beyond the baseline |", "|---|---|---|---|",
        *rows, "",
        f"The default run {verdict} the goal of 2 s ({med['default run']:.2f} s).", "",
        f"Its parts in one interpreter (medians, seconds; {parts[0]['steps']} steps):", "",
        "| part | seconds |", "|---|---|", *prow, ""])
    return report(text, args.out, "bench_valve.md")


if __name__ == "__main__":
    sys.exit(main())
