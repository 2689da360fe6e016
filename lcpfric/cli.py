"""Command line: ``lcpfric backends``, ``lcpfric solve FILE``, ``lcpfric run SCENE``,
``lcpfric study NAME``; every option has its help text and default (``--help``).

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
    obj = read_siconos(args.file, kind=args.kind)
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
    if args.cycles not in (None, "steady") and not (args.cycles.isdigit()
                                                    and int(args.cycles) >= 1):
        raise InputError(f"--cycles: must be an integer ≥ 1 or 'steady', got {args.cycles!r}")
    if args.converged is not None and args.converged < 0:
        raise InputError(f"--converged: must be an integer ≥ 0, got {args.converged}")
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
                    rerun_failed=args.rerun_failed, fresh=args.fresh,
                    report_only=args.report)
    print(f"study {st.name}: {res.ran} cases run, {res.skipped} done before or left out, "
          f"{len(res.failed)} failed; table {res.csv}; report {res.report}")
    return 0


def _scene_list() -> str:
    from .scenes import SCENES

    return "scenes:\n" + "\n".join(f"  {name:10s} {summary}"
                                     for name, (_, _, summary) in SCENES.items())


def _parser() -> argparse.ArgumentParser:
    fmt = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(
        prog="lcpfric",
        description="Quasi-static frictional contact as a linear complementarity problem: "
                    "list the backends, solve a Siconos problem file, run a scene of the "
                    "paper, or run a study. `lcpfric COMMAND --help` explains each.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("backends", help="list the backends and how to install the missing ones",
                   description="List the backends, whether each is "
                   "installed (or the pip extra that brings it) and a summary.")
    s = sub.add_parser("solve", help="solve a Siconos LCP or fc2d file and print the certificate",
                       description="Read a Siconos LCP or 2D friction problem file, solve it "
                       "and print the certificate (and, for a friction problem, the contacts' "
                       "statuses). Exit status 0: found; 1: not found; 2: bad input.")
    s.add_argument("file", help="the problem file (e.g. tests/data/siconos/fc2d/...)")
    s.add_argument("--kind", choices=("lcp", "fc2d"), default=None,
                   help="the file's kind (default: told from its header and name)")
    s.add_argument("--backend", default="lemke",
                   help="a backend of `lcpfric backends` (default: %(default)s)")
    s.add_argument("--tol", type=float, default=1e-10,
                   help="the certificate's relative tolerance (default: %(default)g)")
    r = sub.add_parser("run", help="run a scene of the paper (`lcpfric run --help` lists them)",
                       formatter_class=fmt, epilog=_scene_list(),
                       description="Run a scene: build its problem and load history, follow "
                       "it, print the event table and the comparison with the references, and "
                       "write the report with its figures.")
    r.add_argument("scene", help="the scene's name (listed below)")
    r.add_argument("--backend", default="lemke",
                   help="the backend every step uses (default: %(default)s)")
    r.add_argument("--refine", type=int, default=1,
                   help="split every mesh interval in this many (default: %(default)s, the "
                        "paper's mesh)")
    r.add_argument("--lambda1", type=float, default=None,
                   help="layer: the load amplitude λ₁ of the history 0 → λ₁ → −λ₁ → λ₁ "
                        "(default: the paper's, 2.353)")
    r.add_argument("--cycles", default=None, metavar="N|steady",
                   help="layer: traverse the history N times (then → −λ₁ → λ₁ each time), or "
                        "until the response is steady (at most 20), default 1, the paper's "
                        "history; valve: N lift cycles closed → full lift → closed, default "
                        "2; N ≥ 2 adds the periodic response to the report")
    r.add_argument("--out", default=None,
                   help="a directory for report.md and its figures (default: none written)")
    r.add_argument("--recovery", choices=("lumped", "consistent"), default="lumped",
                   help="how the report's tractions are recovered from the nodal contact "
                        "forces: force / tributary length, or the L2 projection (default: "
                        "%(default)s)")
    r.add_argument("--converged", type=int, default=None, metavar="REFINE",
                   help="layer: the refine of the mesh-converged tractions drawn over the "
                        "report's; 0: none (default: the committed ones of refine 8 where "
                        "they are of the same scene and history, else refine 8 is run)")
    r.add_argument("--find-reload-threshold", action="store_true",
                   help="layer: also find, by bisection over λ₁, the amplitude above which "
                        "reloading slips again (default: off)")
    t = sub.add_parser("study", help="run a study of studies/ (resumable; `--list` shows them)",
                       description="Run a study: its cases not yet in the journal, then its "
                       "table and report. An interrupted study resumes where it stopped.")
    t.add_argument("name", nargs="?", help="the study's name (default: list them)")
    t.add_argument("--list", action="store_true", help="list the studies and exit (default: off)")
    t.add_argument("--dir", default=None, help="where the study modules are (default studies/)")
    t.add_argument("--out", default=None, help="default: results/ beside the study module")
    t.add_argument("--executor", choices=("serial", "processes", "dask"), default="serial",
                   help="where the cases run (default: %(default)s)")
    t.add_argument("--workers", type=int, default=None,
                   help="processes or Dask workers (default: 2)")
    t.add_argument("--scheduler", default=None,
                   help="a Dask scheduler address (default: a local cluster)")
    t.add_argument("--time-limit", type=float, default=None,
                   help="seconds per case; a case past it is recorded as failed (default: none)")
    t.add_argument("--rerun-failed", action="store_true",
                   help="run again the cases recorded as failed (default: off)")
    t.add_argument("--fresh", action="store_true",
                   help="start over; the old journal is kept beside (default: off)")
    t.add_argument("--report", action="store_true",
                   help="run no case: rebuild the table and the report (and its figures) "
                        "from the journal alone (default: off)")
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
