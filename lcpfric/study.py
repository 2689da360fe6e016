"""The study engine: a grid of cases → an executor → a resumable tidy table → a report.

A :class:`Study` is a name, a list of independent cases (dicts of plain parameters) and a
function that runs one case and returns its rows (a dict, or a list of dicts: one row per
case and step, say). :func:`run_study` runs the cases not yet done

* serially (``executor="serial"``, the default),
* in local processes (``"processes"``, ``workers`` of them), or
* on a Dask cluster (``"dask"``: ``dask.distributed`` on the ``scheduler`` address given, or
  on a local cluster of ``workers`` processes),

and appends each case's rows to a journal (``<out>/<name>.jsonl``, one JSON object per line)
as soon as the case finishes. A case already in the journal is skipped, so a study that is
interrupted resumes where it stopped; a case that raises (or outlives ``time_limit``) is
recorded as one row with ``status="failed"`` and the error, and the study carries on
(``rerun_failed=True`` tries those again). At the end the tidy table is written as
``<name>.csv`` (every case on record: a grid that grows keeps its old rows) and the study's
report (markdown) as ``<name>.md``.

Every row carries ``case`` (a stable id of the case's parameters), the parameters
themselves, ``status`` (``"ok"`` or ``"failed"``), ``error`` and ``seconds``.

The command line runs the studies of the ``studies/`` directory: ``lcpfric study NAME`` loads
``studies/NAME.py`` and runs its ``STUDY`` (``lcpfric study --list`` shows them).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import math
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError
from .optional import check, require

__all__ = ["Study", "StudyResult", "run_study", "case_id", "load_study", "study_names",
           "machine", "machines", "progress_line"]

EXECUTORS = ("serial", "processes", "dask")
_RESERVED = ("case", "status", "error", "seconds", "machine")


@dataclass(frozen=True)
class Study:
    """A named grid of cases and the function that runs one.

    ``run(case)`` returns a dict or a list of dicts (the case's rows); for the
    ``processes`` and ``dask`` executors it must be a module-level function. ``report(df)``
    returns markdown from the tidy table (default: counts of ok and failed cases).
    """

    name: str
    cases: list[dict] | Callable[[], Iterable[dict]]
    run: Callable[[dict], dict | list[dict]]
    report: Callable | None = None
    description: str = ""

    def case_list(self) -> list[dict]:
        cases = list(self.cases() if callable(self.cases) else self.cases)
        ids = set()
        for c in cases:
            if not isinstance(c, dict):
                raise InputError(f"study {self.name!r}: a case must be a dict, got {c!r}")
            bad = [k for k in c if k in _RESERVED]
            if bad:
                raise InputError(f"study {self.name!r}: case fields {bad} are reserved")
            cid = case_id(c)
            if cid in ids:
                raise InputError(f"study {self.name!r}: case {c} appears twice")
            ids.add(cid)
        return cases


@dataclass
class StudyResult:
    """What :func:`run_study` did: the tidy table and the cases run, skipped and failed."""

    table: object  # pandas.DataFrame
    ran: int
    skipped: int
    failed: list[dict] = field(default_factory=list)
    journal: Path | None = None
    csv: Path | None = None
    report: Path | None = None


def case_id(case: dict) -> str:
    """A stable id of a case: a short hash of its parameters (order-independent)."""
    text = json.dumps(case, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def _jsonable(v):
    if hasattr(v, "item") and getattr(v, "ndim", 1) == 0:  # numpy scalars
        v = v.item()
    if isinstance(v, str | int | float | bool) or v is None:  # (inf and nan as Python's json)
        return v
    return str(v)


def _run_one(run, case: dict, time_limit: float | None) -> list[dict]:
    """Run one case, never raising: its rows, or one failure row."""
    t0 = time.perf_counter()
    try:
        if time_limit:
            from .testing import time_limit as limit

            with limit(int(math.ceil(time_limit))):
                out = run(case)
        else:
            out = run(case)
        rows = [out] if isinstance(out, dict) else list(out) if isinstance(out, list | tuple) \
            else None
        if not rows or not all(isinstance(r, dict) for r in rows):
            raise TypeError(f"run(case) must return a dict or a list of dicts, got {out!r}")
        clash = sorted({k for r in rows for k in r if k in _RESERVED or k in case})
        if clash:
            raise KeyError(f"run(case) returned fields {clash}, which are the engine's or "
                           "the case's own")
        status, error = "ok", ""
    except Exception as exc:  # recorded; the study carries on
        rows = [{}]
        status = "failed"
        error = f"{type(exc).__name__}: {exc}"[:500]
        traceback.print_exc(file=sys.stderr)
    return _rows(case, rows, status, error, time.perf_counter() - t0)


def _rows(case, rows, status, error, seconds):
    cid = case_id(case)
    out = []
    for r in rows:
        row = {"case": cid, **case, **r, "status": status, "error": error, "seconds": seconds,
               "machine": machine()}
        out.append({k: _jsonable(v) for k, v in row.items()})
    return out


@functools.cache
def machine() -> str:
    """The versions and the processor a case ran with (recorded in each row, so that a
    report rebuilt from the table says what it was measured on, not what rebuilt it)."""
    import platform

    import numpy
    import scipy

    from . import __version__

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            names = [ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    return (f"lcpfric {__version__}, numpy {numpy.__version__}, scipy {scipy.__version__}, "
            f"Python {platform.python_version()}; {cpu}, {os.cpu_count()} cores")


def machines(df) -> str:
    """What the rows of ``df`` ran on (:func:`machine`), for a report's header: one line,
    or one per distinct setting with its count of cases; rows from before it was recorded
    are counted as not recorded."""
    if not len(df):
        return "no cases on record"
    col = df["machine"] if "machine" in df else None
    per = {}
    for cid, m in zip(df["case"], col if col is not None else [None] * len(df), strict=True):
        per.setdefault(m if isinstance(m, str) and m else "not recorded", set()).add(cid)
    if len(per) == 1:
        return f"Run with {next(iter(per))}."
    return "Run with: " + "; ".join(f"{m} ({len(c)} cases)" for m, c in
                                    sorted(per.items(), key=lambda kv: -len(kv[1]))) + "."


def _lost(case, exc) -> list[dict]:
    """The failure row of a case whose worker did not come back (it died, or the pool
    broke): the case is recorded, and ``rerun_failed`` runs it again."""
    return _rows(case, [{}], "failed", f"worker lost: {type(exc).__name__}: {exc}"[:500],
                 float("nan"))


def _read_journal(path: Path) -> list[dict]:
    rows = []
    if path.exists():
        with path.open() as fh:
            for line in fh:
                line = line.strip()
                if line:
                    try:
                        rows.append(json.loads(line))
                    except json.JSONDecodeError:  # a line cut short by an interruption
                        continue
    return rows


def _default_report(study: Study, df) -> str:
    n_ok = df.loc[df.status == "ok", "case"].nunique() if len(df) else 0
    failed = df[df.status == "failed"] if len(df) else df
    lines = [f"# Study {study.name}", "", study.description, "", machines(df), "",
             f"{n_ok} cases ok, {failed.case.nunique() if len(failed) else 0} failed."]
    if len(failed):
        lines += ["", "| case | error |", "|---|---|"]
        lines += [f"| {r.case} | {r.error} |" for r in failed.itertuples()]
    return "\n".join(lines) + "\n"


def run_study(study: Study, out, *, executor: str = "serial", workers: int | None = None,
              scheduler: str | None = None, time_limit: float | None = None,
              rerun_failed: bool = False, only: Callable[[dict], bool] | None = None,
              fresh: bool = False, progress: Callable[[str], None] | None = None,
              report_only: bool = False) -> StudyResult:
    """Run the cases of ``study`` not yet in ``out`` and write its table and report.

    Parameters
    ----------
    study : Study
    out : path
        Directory of the journal, the CSV table and the report (created if needed).
    executor : {"serial", "processes", "dask"}
    workers : int, optional
        Worker processes (``processes``; ``dask`` without a scheduler). Default 2.
    scheduler : str, optional
        Address of a running Dask scheduler (``executor="dask"``).
    time_limit : float, optional
        Seconds per case; a case that runs longer is recorded as failed (serial and
        processes executors: a signal in the process that runs the case).
    rerun_failed : bool
        Run the cases recorded as failed again (their old rows are dropped).
    only : callable, optional
        Run only the cases for which ``only(case)`` is true (the others stay as they are).
    fresh : bool
        Start over: the old journal is kept as ``<name>.jsonl.old`` and every case is run.
    progress : callable, optional
        Called with one line per finished case (default: print to stderr).
    report_only : bool
        Run no case: the table and the report from the journal alone (the cases not on
        record are counted as skipped).
    """
    if executor not in EXECUTORS:
        raise InputError(f"executor: expected one of {EXECUTORS}, got {executor!r}")
    if workers is not None and workers < 1:
        raise InputError(f"workers: must be ≥ 1, got {workers}")
    if scheduler is not None and executor != "dask":
        raise InputError("scheduler: only with executor='dask'")
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"time_limit: must be > 0 seconds, got {time_limit}")
    if report_only and (fresh or rerun_failed):
        raise InputError("report_only: not with fresh or rerun_failed (it runs no case)")
    if time_limit is not None and executor == "dask":
        raise InputError("time_limit: not with executor='dask' (its workers run cases in "
                         "threads, where no alarm signal reaches them)")
    pd = require("pandas", "studies", "a study")
    if executor == "dask":
        check("distributed", "studies", "executor='dask'")
    say = progress or (lambda s: print(s, file=sys.stderr))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / f"{study.name}.jsonl"
    cases = study.case_list()
    if fresh and journal.exists():
        journal.replace(journal.with_name(journal.name + ".old"))
    old = _read_journal(journal)
    failed_ids = {r["case"] for r in old if r.get("status") == "failed"}
    if rerun_failed and failed_ids:
        old = [r for r in old if r["case"] not in failed_ids]
        _rewrite(journal, old)
    done = {r["case"] for r in old}
    todo = [] if report_only else [c for c in cases if case_id(c) not in done
                                   and (only is None or only(c))]
    if report_only and not old:
        raise InputError(f"report_only: no journal of study {study.name!r} in {out}")
    skipped = len(cases) - len(todo)
    say(f"study {study.name}: {len(todo)} cases to run, {skipped} done or left out")
    ran, failures = 0, []
    if journal.exists() and journal.stat().st_size:
        with journal.open("rb") as fh:
            fh.seek(-1, 2)
            cut = fh.read(1) != b"\n"
        if cut:  # the last line was cut short by an interruption: start a new one
            with journal.open("a") as fh:
                fh.write("\n")
    t_start = time.perf_counter()
    with journal.open("a") as fh:
        for rows in _execute(study.run, todo, executor, workers or 2, scheduler, time_limit):
            for r in rows:
                fh.write(json.dumps(r) + "\n")
            fh.flush()
            ran += 1
            r0 = rows[0]
            if r0["status"] == "failed":
                failures.append(r0)
            say(progress_line(ran, len(todo), len(failures), time.perf_counter() - t_start)
                + f" case {r0['case']}: {r0['status']}"
                + (f" ({r0['error']})" if r0["error"] else f" in {r0['seconds']:.2f} s"))
    df = pd.DataFrame(_read_journal(journal))  # every case on record, this grid's or not
    csv = out / f"{study.name}.csv"
    df.to_csv(csv, index=False)
    md = out / f"{study.name}.md"
    md.write_text((study.report or (lambda d: _default_report(study, d)))(df))
    return StudyResult(df, ran, skipped, failures, journal, csv, md)


def progress_line(done: int, total: int, failed: int, elapsed: float, width: int = 20) -> str:
    """``[#####···············]  5/20 cases, 1 failed, 12 s, about 36 s left``: the bar of a
    running study (the time left extrapolated from the mean time per case so far).

    >>> progress_line(5, 20, 1, 12.0)
    '[#####...............]  5/20 cases, 1 failed, 12 s, about 36 s left'
    """
    filled = round(width * done / total) if total else width
    left = elapsed / done * (total - done) if done else math.nan
    eta = "" if done == total or not math.isfinite(left) else f", about {_duration(left)} left"
    return (f"[{'#' * filled}{'.' * (width - filled)}] {done:>{len(str(total))}}/{total} cases"
            f", {failed} failed, {_duration(elapsed)}{eta}")


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _rewrite(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
    tmp.replace(path)


def _execute(run, cases, executor, workers, scheduler, time_limit):
    """Yield each case's rows as it finishes (in completion order)."""
    if not cases:
        return
    if executor == "serial":
        for c in cases:
            yield _run_one(run, c, time_limit)
    elif executor == "processes":
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_run_one, run, c, time_limit): c for c in cases}
            for f in as_completed(futures):
                try:
                    yield f.result()
                except Exception as exc:  # e.g. a native solver crashed its process
                    yield _lost(futures[f], exc)
    else:
        yield from _dask(run, cases, workers, scheduler)


def _dask(run, cases, workers, scheduler):
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise InputError("executor='dask' needs dask.distributed: "
                         "`pip install 'lcpfric[studies]'`") from None
    import cloudpickle

    module = sys.modules.get(getattr(run, "__module__", ""), None)
    if getattr(module, "_lcpfric_study_file", False):  # a study loaded from its file: its
        cloudpickle.register_pickle_by_value(module)  # functions travel by value
    blob = cloudpickle.dumps(run)  # (dask would pickle by reference where it can)
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    client = Client(scheduler if scheduler is not None else cluster)
    try:
        futures = client.map(_run_pickled, [blob] * len(cases), cases, pure=False)
        case_of = {f.key: c for f, c in zip(futures, cases, strict=True)}
        for f in as_completed(futures):
            try:
                yield f.result()
            except Exception as exc:  # e.g. KilledWorker
                yield _lost(case_of[f.key], exc)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _run_pickled(blob: bytes, case: dict) -> list[dict]:
    import cloudpickle

    return _run_one(cloudpickle.loads(blob), case, None)


# ------------------------------------------------------------------ studies on file
def _study_dirs(extra: str | None) -> list[Path]:
    dirs = [Path(extra)] if extra else []
    dirs.append(Path.cwd() / "studies")
    dirs.append(Path(__file__).resolve().parent.parent / "studies")  # a source checkout
    out = []
    for d in dirs:
        if d.is_dir() and d.resolve() not in [o.resolve() for o in out]:
            out.append(d)
    return out


def study_names(directory: str | None = None) -> dict[str, Path]:
    """The studies on file: ``studies/*.py`` modules that define ``STUDY``."""
    found = {}
    for d in _study_dirs(directory):
        for f in sorted(d.glob("*.py")):
            if f.stem not in found and "STUDY" in f.read_text(errors="ignore"):
                found[f.stem] = f
    return found


def load_study(name: str, directory: str | None = None) -> Study:
    """The ``STUDY`` of ``studies/<name>.py`` (see :func:`study_names`)."""
    files = study_names(directory)
    if name not in files:
        raise InputError(f"study {name!r}: not found; studies: {', '.join(files) or 'none'} "
                         f"(in {', '.join(str(d) for d in _study_dirs(directory)) or 'none'})")
    modname = f"lcpfric_study_{name}"
    spec = importlib.util.spec_from_file_location(modname, files[name])
    module = importlib.util.module_from_spec(spec)
    module._lcpfric_study_file = True
    sys.modules[modname] = module  # so that forked worker processes can unpickle its functions
    spec.loader.exec_module(module)
    study = getattr(module, "STUDY", None)
    if not isinstance(study, Study):
        raise InputError(f"study {name!r}: {files[name]} has no STUDY = Study(...)")
    return study
