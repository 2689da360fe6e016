"""The main job's wall time beyond Python, numpy and scipy, and the floor figures set.

Run: ``python studies/bench_main_job.py [--repeat 5] [--out DIR]``: prints the table; with
``--out`` also writes ``DIR/bench_main_job.md`` (the committed one is in ``studies/results``).

Three commands, each a fresh interpreter, run in turn (A B C A B C …) so that a drifting
machine moves them together; each reported as the median wall time of ``repeat`` runs:

* **baseline**: ``python -c "import numpy, scipy.sparse, scipy.linalg, scipy.sparse.linalg"``
  (what the target is measured beyond);
* **floor**: the baseline's imports, then matplotlib and three figures of 1 × 3 panels at
  the report's size and resolution, each panel with one 40-point curve, tick labels, a title
  and an x label, saved as PNG: the least that three readable report figures cost;
* **main job**: ``python -m lcpfric run layer --out DIR`` (Example 1, its tables, the report
  and its three figures).

The report gives each one's median and its excess over the baseline.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile

from benchtools import BASELINE, in_turn, out_option, report

FLOOR = BASELINE + """
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
x = np.linspace(-4, 4, 40)
for k in range(3):
    fig = Figure(figsize=(12.5, 4.4)); FigureCanvasAgg(fig)
    for j, ax in enumerate(fig.subplots(1, 3, sharey=True)):
        ax.plot(x, np.sin(x + j), "o-", ms=3)
        ax.set_title(f"panel {j}", y=1.0); ax.set_xlabel("x / a")
    fig.savefig(f"{OUT}/floor{k}.png", dpi=110, pil_kwargs={"compress_level": 1})
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each (default: 5)")
    out_option(ap)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as out:
        cmds = {
            "baseline": [sys.executable, "-c", BASELINE],
            "floor": [sys.executable, "-c", FLOOR.replace("{OUT}", out)],
            "main job": [sys.executable, "-m", "lcpfric", "run", "layer", "--out", out],
        }
        times = in_turn(cmds, args.repeat)
    med = {name: statistics.median(t) for name, t in times.items()}
    base = med["baseline"]
    rows = [f"| {name} | {med[name]:.2f} | {min(t):.2f} … {max(t):.2f} | "
            f"{med[name] - base:+.2f} |" for name, t in times.items()]
    text = "\n".join([
        "# The main job against its floor", "",
        f"`python studies/bench_main_job.py --repeat {args.repeat}` on {platform.machine()}, "
        f"Python {platform.python_version()}; wall seconds, the median of {args.repeat} runs "
        "of each, run in turn.", "",
        "| command | median | min … max | beyond the baseline |", "|---|---|---|---|",
        *rows, "",
        "The floor is three minimal 1 × 3-panel matplotlib figures with nothing of the "
        "mechanics: what the figures of a report cost at the least on this machine.", ""])
    return report(text, args.out, "bench_main_job.md")


if __name__ == "__main__":
    sys.exit(main())
