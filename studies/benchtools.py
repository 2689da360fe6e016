"""What the benchmark scripts share: the ``--out`` option and its writing, and timing fresh
interpreters in turn. Imported by the scripts beside it (their directory is on the path when
one runs as ``python studies/NAME.py``)."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The baseline the command-line benchmarks are measured beyond: Python, numpy and scipy.
BASELINE = "import numpy, scipy.sparse, scipy.linalg, scipy.sparse.linalg"


def out_option(ap: argparse.ArgumentParser) -> None:
    """``--out DIR``: where to write the result file (default: print only)."""
    ap.add_argument("--out", type=Path, default=None,
                    help="a directory to write the result file into (default: print only; "
                         "the committed results are in studies/results)")


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def in_turn(cmds: dict[str, list[str]], repeat: int) -> dict[str, list[float]]:
    """Each command's wall times over ``repeat`` rounds, the commands run in turn in each
    round (after one warm-up run of each, for the file caches)."""
    for cmd in cmds.values():
        _wall(cmd)
    times = {name: [] for name in cmds}
    for _ in range(repeat):
        for name, cmd in cmds.items():
            times[name].append(_wall(cmd))
    return times


def report(text: str, out: Path | None, name: str) -> int:
    """Print ``text``; write it to ``out/name`` too when ``out`` is given (``--out``)."""
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(text, encoding="utf-8")
    print(text)
    return 0


def load_compiled_loop() -> str:
    """Load Lemke's compiled pivoting loop now, when numba is installed (as a process that
    has pivoted for a second has it loaded: ``engine="auto"`` then uses it), so that what is
    timed is the loop, not when it happens to load. Returns what the timings ran with."""
    from lcpfric.backends._kernel import compiled

    if compiled() is None:
        return "numba not installed (the numpy loop)"
    import numba

    return f"numba {numba.__version__}, the compiled loop loaded up front"



def checkout(rev: str, into: Path) -> Path:
    """``git archive rev`` of this repository unpacked into ``into``."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(into, filter="data")
    return into


def run_probe(code: str, code_dir: Path, *args: str) -> dict:
    """Run the script ``code`` in a fresh interpreter on the library in ``code_dir`` (first
    on the path, and the working directory: ``python -c`` puts that first too) with
    ``code_dir`` and ``args`` as its arguments; returns the JSON of its last line."""
    out = subprocess.run([sys.executable, "-c", code, str(code_dir), *args], check=True,
                         capture_output=True, text=True, cwd=str(code_dir),
                         env={**os.environ, "PYTHONPATH": str(code_dir)})
    return json.loads(out.stdout.strip().splitlines()[-1])
