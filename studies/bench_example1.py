"""Example 1 on refined meshes: CPU seconds of the build (mesh and stiffness, condensation,
the problem) and of the whole history, for this checkout and, in the same run, for another
revision of it.

Run: ``python studies/bench_example1.py [--refine 1 4 10] [--repeat 3] [--baseline REV]
[--out DIR]``: prints the table; with ``--out`` also writes ``DIR/bench_example1.md``.

Each measurement is a fresh interpreter on one BLAS thread that builds the scene and runs its
history twice (the first run loads the code and warms the caches; the second is measured by
``time.process_time``; the condensation's column includes the stiffness assembly, which it
asks for first, and the flexibility ``B``, wherever it is formed); with ``--baseline REV``
the same script runs on ``git archive REV`` in a temporary directory, the two alternating
(A B A B …) so that a drifting machine moves both. The medians of ``repeat`` runs are
reported, and the ratio of this checkout to the baseline.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
from pathlib import Path

from benchtools import ROOT, checkout, out_option, report, run_probe

# one measurement, in a fresh interpreter whose path starts with the code to measure
PROBE = r"""
import json, sys, time
from lcpfric.threads import blas_limit
import lcpfric.fem.model as model
from lcpfric.scenes.layer import layer, run
refine = int(sys.argv[2])
parts = {}
condense = model.condense
def timed(*a, **k):
    c = time.process_time()
    out = condense(*a, **k)
    parts["condensation"] = parts.get("condensation", 0.0) + time.process_time() - c
    return out
model.condense = timed
import functools
from lcpfric.fem.condense import Condensed
lazy = Condensed.__dict__.get("B")
if isinstance(lazy, functools.cached_property):  # B formed when first asked for: time it too
    def formed(self, _f=lazy.func):
        c = time.process_time()
        out = _f(self)
        parts["condensation"] = parts.get("condensation", 0.0) + time.process_time() - c
        return out
    prop = functools.cached_property(formed)
    prop.__set_name__(Condensed, "B")
    Condensed.B = prop
with blas_limit(1):
    for _ in range(2):
        parts.clear()
        c0 = time.process_time()
        scene = layer(refine=refine)
        c1 = time.process_time()
        res = run(scene)
        c2 = time.process_time()
import lcpfric
assert lcpfric.__file__.startswith(sys.argv[1]), (lcpfric.__file__, sys.argv[1])
print(json.dumps(dict(k=scene.problem.k, n=scene.problem.lcp().n, build=c1 - c0,
                      condensation=parts.get("condensation", 0.0), history=c2 - c1,
                      steps=len(res.path.steps))))
"""


def probe(code_dir: Path, refine: int) -> dict:
    return run_probe(PROBE, code_dir, str(refine))


def median_of(runs: list[dict]) -> dict:
    out = dict(runs[0])
    for key in ("build", "condensation", "history"):
        out[key] = statistics.median(r[key] for r in runs)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--refine", type=int, nargs="*", default=[1, 4, 10])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", default=None,
                    help="a revision to measure in the same run (e.g. a commit before a change)")
    out_option(ap)
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = checkout(args.baseline, Path(tmp)) if args.baseline else None
        for refine in args.refine:
            now, then = [], []
            for _ in range(args.repeat):
                now.append(probe(ROOT, refine))
                if base is not None:
                    then.append(probe(base, refine))
            rows.append((refine, median_of(now), median_of(then) if then else None))
    head = ("| refine | contact nodes | n | steps | build s | of which condensation s "
            "(stiffness assembly included) | "
            "history s | build + history s |")
    if args.baseline:
        head += f" baseline {args.baseline}: build + history s | ratio |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for refine, a, b in rows:
        total = a["build"] + a["history"]
        line = (f"| {refine} | {a['k']} | {a['n']} | {a['steps']} | {a['build']:.3f} | "
                f"{a['condensation']:.3f} | {a['history']:.3f} | {total:.3f} |")
        if b is not None:
            tb = b["build"] + b["history"]
            line += f" {tb:.3f} (build {b['build']:.3f}, history {b['history']:.3f}) | " \
                    f"{total / tb:.2f} |"
        lines.append(line)
    text = ("# Example 1: CPU seconds of build and history per mesh\n\n"
            f"Python {platform.python_version()}, {platform.machine()}, one BLAS thread, "
            f"medians of {args.repeat} fresh interpreters (each: the second of two runs)\n\n"
            + "\n".join(lines) + "\n")
    return report(text, args.out, "bench_example1.md")


if __name__ == "__main__":
    raise SystemExit(main())
