"""Command line: ``lcpfric backends``, ``lcpfric solve FILE``, ``lcpfric run SCENE``,
``lcpfric study NAME``.

Bad arguments exit with a one-line message and status 2.
"""

from __future__ import annotations

import argparse
import sys
import time

from .errors import LcpfricError

__all__ = ["main"]


def _backends(args) -> int:
    from .backends import backend_info

    for row in backend_info():
        mark = "installed" if row["installed"] else f"pip install 'lcpfric[{row['extra']}]'"
        print(f"{row['name']:24s} {mark:32s} {row['summary']}")
    return 0


def _solve(args) -> int:
    import numpy as np

    from . import solve
    from .io import read_siconos

    t0 = time.perf_counter()
    obj = read_siconos(args.file)
    lcp = obj if hasattr(obj, "M") else obj.lcp()
    t_read = time.perf_counter() - t0
    sol = solve(lcp, args.backend, tol=args.tol)
    print(f"{args.file}: n = {lcp.n}" + (f", {obj.k} contacts" if hasattr(obj, "k") else "")
          + f" (read in {t_read:.2f} s)")
    print(sol.summary())
    if hasattr(obj, "forces") and sol.found:
        f = obj.forces(sol)
        c = sol.residuals.contact  # the problem's force and displacement scales
        closed = f.P > args.tol * c.force
        slipping = closed & (np.abs(f.D_T) > args.tol * c.displacement)
        print(f"contacts closed {int(closed.sum())}, slipping {int(slipping.sum())}, "
              f"open {int((~closed).sum())}; total normal force {f.P.sum():.6g}")
    return 0 if sol.found else 1


def _check_run_args(args) -> None:
    """Reject bad ``run`` arguments before any work (InputError/BackendNotFound: status 2)."""
    import math
    import os
    import tempfile

    from .backends import require_backend
    from .errors import InputError

    if args.refine < 1:
        raise InputError(f"--refine: must be an integer ≥ 1, got {args.refine}")
    if args.lambda1 is not None and not (math.isfinite(args.lambda1) and args.lambda1 > 0):
        raise InputError(f"--lambda1: must be a finite number > 0, got {args.lambda1}")
    require_backend(args.backend, "--backend")
    if args.out is not None:
        try:
            os.makedirs(args.out, exist_ok=True)
            with tempfile.TemporaryFile(dir=args.out):
                pass
        except OSError as exc:
            why = exc.strerror or str(exc)
            raise InputError(f"--out: cannot write to {args.out!r} ({why})") from None


def _run(args) -> int:
    from . import scenes

    _check_run_args(args)
    return scenes.run_cli(args)


def _study(args) -> int:
    from .errors import InputError
    from .study import load_study, run_study, study_names

    files = study_names(args.dir)
    if args.list or args.name is None:
        for name, f in files.items():
            print(f"{name:24s} {f}")
        return 0
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: must be ≥ 1, got {args.workers}")
    st = load_study(args.name, args.dir)
    out = args.out or files[args.name].parent / "results"
    res = run_study(st, out, executor=args.executor, workers=args.workers,
                    scheduler=args.scheduler, time_limit=args.time_limit,
                    rerun_failed=args.rerun_failed, fresh=args.fresh)
    print(f"study {st.name}: {res.ran} cases run, {res.skipped} done before or left out, "
          f"{len(res.failed)} failed; table {res.csv}; report {res.report}")
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lcpfric", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("backends", help="list backends and how to install the missing ones")
    s = sub.add_parser("solve", help="solve a Siconos LCP or fc2d file and print the certificate")
    s.add_argument("file")
    s.add_argument("--backend", default="lemke")
    s.add_argument("--tol", type=float, default=1e-10)
    r = sub.add_parser("run", help="run a scene (see `lcpfric run --help`)")
    r.add_argument("scene")
    r.add_argument("--backend", default="lemke")
    r.add_argument("--refine", type=int, default=1)
    r.add_argument("--lambda1", type=float, default=None)
    r.add_argument("--out", default=None)
    r.add_argument("--find-reload-threshold", action="store_true")
    t = sub.add_parser("study", help="run a study of studies/ (resumable; `--list` shows them)")
    t.add_argument("name", nargs="?")
    t.add_argument("--list", action="store_true")
    t.add_argument("--dir", default=None, help="where the study modules are (default studies/)")
    t.add_argument("--out", default=None, help="default: results/ beside the study module")
    t.add_argument("--executor", choices=("serial", "processes", "dask"), default="serial")
    t.add_argument("--workers", type=int, default=None)
    t.add_argument("--scheduler", default=None, help="a Dask scheduler address")
    t.add_argument("--time-limit", type=float, default=None, help="seconds per case")
    t.add_argument("--rerun-failed", action="store_true")
    t.add_argument("--fresh", action="store_true", help="start over (the old journal is kept)")
    return p


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    handler = {"backends": _backends, "solve": _solve, "run": _run,
               "study": _study}[args.command]
    try:
        return handler(args)
    except LcpfricError as exc:
        print(f"lcpfric: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"lcpfric: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
