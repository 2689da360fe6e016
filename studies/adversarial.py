"""The adversarial suite as a report: every generator of ``tests/adversarial.py`` through each
backend, each answer judged by the suite's independent checker.

Run: ``python studies/adversarial.py [--backends lemke osqp ...] [--quick] [--large]``.
Lemke gets every case (LCPs and contact problems, at unit scale and scaled: × 1e-8, × 1e8,
random row and column factors, other physical units); the QP backends, which need the
structured problem, get the ContactProblem cases (unit and physical-unit copies) and the
Siconos fc2d problems. Prints a markdown table (backend | tried | found and right | found but
wrong | missed, per status | time-limited | errors) and every found-but-wrong case by name,
and writes the same to ``studies/results/adversarial.md`` with the versions in the header.
``--large`` adds the Siconos problems with n > 300 (minutes); ``--search-traps`` reruns the
search behind ``adversarial.TRAPS`` instead.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import warnings
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import adversarial as A  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402

import lcpfric  # noqa: E402


def lemke_cases(quick: bool, large: bool):
    cases = [c for g in A.LEMKE_GROUPS for c in A.lemke_cases(g, quick=quick)]
    if large:
        cases += A.large_cases()
    return cases


def qp_cases(quick: bool, large: bool):
    cases = A.qp_cases(quick=quick)
    fc2d = [c for c in A.base_cases("siconos") if c.problem0 is not None]
    cases += A.with_copies(fc2d, physical=1) if not quick else fc2d
    if large:
        cases += [c for c in A.large_cases() if c.scaling.label == "unit"]
    # the LCP-level copies carry no ContactProblem: the QP backends would solve a different
    # (direct, nonconvex) formulation of them; keep the structured cases only
    return [c for c in cases if c.problem is not None or
            (c.scaling.label == "unit" and c.problem0 is not None)]


def run_backend(backend: str, cases, workers: int = 2, progress: bool = True):
    """Every case, in batches by kind and scaling (so that the hang guard of
    :func:`adversarial.run_all`, which stops a batch after repeated hangs, only stops
    that batch), in ``workers`` processes."""
    batches: dict = {}
    for c in cases:
        batches.setdefault((c.kind, A.variant_class(c)), []).append(c)
    out = []
    t0 = time.perf_counter()
    for key, batch in batches.items():
        out += A.run_all(batch, backend, workers=workers, max_hangs=3, time_limit=10.0)
        if progress:
            print(f"  {backend} {key[0]}/{key[1]}: {len(batch)} cases, "
                  f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    return out, time.perf_counter() - t0


def table(results) -> list[str]:
    lines = ["| backend | problems tried | found and right | found but wrong | missed "
             "(per status) | of which no solution exists | guaranteed misses | time-limited "
             "| errors (hangs) | not run | seconds |",
             "|" + "---|" * 11]
    for b, (vs, secs) in results.items():
        s = A.summarize(vs)
        miss = ", ".join(f"{k}: {v}" for k, v in sorted(s["miss_status"].items())) or "–"
        lines.append(f"| {b} | {s['tried']} | {s['right']} | {s['wrong']} | {s['missed']} "
                     f"({miss}) | {s['missed_none']} | {s['guaranteed']} | {s['limited']} | "
                     f"{s['error']} ({s['hang']}) | {s['not_run']} | {secs:.1f} |")
    return lines


def by_kind(results) -> list[str]:
    lines = ["| backend | kind / scaling | tried | wrong | guaranteed misses | errors |",
             "|" + "---|" * 6]
    for b, (vs, _) in results.items():
        cnt = Counter()
        for v in vs:
            parts = v.case.split("/")
            key = (parts[0], parts[2] if len(parts) > 2 else "unit")
            cnt[key, "tried"] += 1
            cnt[key, "wrong"] += v.verdict == "wrong"
            cnt[key, "g"] += v.guaranteed_miss
            cnt[key, "err"] += v.verdict in ("error", "not-run")
        keys = sorted({k for k, _ in cnt})
        for k in keys:
            if cnt[k, "wrong"] or cnt[k, "g"] or cnt[k, "err"]:
                lines.append(f"| {b} | {k[0]} / {k[1]} | {cnt[k, 'tried']} | {cnt[k, 'wrong']} "
                             f"| {cnt[k, 'g']} | {cnt[k, 'err']} |")
    return lines


def details(results, limit: int) -> list[str]:
    """Per backend: the found-but-wrong cases (worst first, up to ``limit``), then the
    guaranteed misses, errors and hangs (up to ``limit`` each; not-run cases are counted)."""
    lines = []
    for b, (vs, _) in results.items():
        wrong = sorted((v for v in vs if v.verdict == "wrong"), key=lambda v: -min(v.worst, 1e300))
        other = [v for v in vs if v.verdict == "error" or (v.guaranteed_miss and
                                                         v.verdict != "error")]
        not_run = sum(v.verdict == "not-run" for v in vs)
        if not (wrong or other or not_run):
            continue
        lines += ["", f"### {b}: {len(wrong)} found-but-wrong, "
                      f"{sum(v.guaranteed_miss for v in vs)} guaranteed misses, "
                      f"{sum(v.verdict == 'error' for v in vs)} errors, {not_run} not run", ""]
        for group in (wrong, other):
            lines += [f"- `{v.line()}`" for v in group[:limit]]
            if len(group) > limit:
                lines.append(f"- … and {len(group) - limit} more (`--limit`)")
        errs = Counter(v.status for v in vs if v.verdict in ("error", "not-run"))
        for msg, n in errs.most_common(3):
            lines.append(f"- ×{n}: `{msg}`")
    return lines


def search_traps(seed: int = 0, draws: int = 20000) -> None:
    """Integer LCPs (M in −2 … 2, r in −2 … 0, n = 2 and 3) with a solution that Lemke from
    w = 0 finds, but not with artificial_leaves_on_tie=False (a false ray): the tie traps."""
    rng = np.random.default_rng(seed)
    seen = set()
    for n, count in ((2, draws), (3, 3 * draws)):
        for _ in range(count):
            M = rng.integers(-2, 3, (n, n)).astype(float)
            r = rng.integers(-2, 1, n).astype(float)
            key = (M.tobytes(), r.tobytes())
            if r.min() >= 0 or key in seen:
                continue
            seen.add(key)
            lcp = lcpfric.LCP(M, r)
            if lcpfric.solve(lcp, crash_start=False, artificial_leaves_on_tie=False).found:
                continue
            if A.enumerate_solutions(M, r)[0] and lcpfric.solve(lcp, crash_start=False).found:
                print(M.astype(int).tolist(), r.astype(int).tolist())


def library_label() -> str:
    """Where lcpfric was imported from and, in a git checkout, its commit (``+dirty`` when
    ``lcpfric/`` has uncommitted changes)."""
    import subprocess

    root = Path(lcpfric.__file__).resolve().parents[1]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "lcpfric"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return f"commit {rev}{'+dirty' if dirty else ''} at `{root}`"
    except (OSError, subprocess.CalledProcessError):
        return f"`{root}` (not a git checkout)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--backends", nargs="+", default=None,
                    help="backends to run (default: every installed one)")
    ap.add_argument("--quick", action="store_true", help="a fifth of the cases")
    ap.add_argument("--large", action="store_true", help="add the Siconos problems n > 300")
    ap.add_argument("--limit", type=int, default=40, help="failing cases listed per backend")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (0: in-process)")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "adversarial.md")
    ap.add_argument("--append", action="store_true",
                    help="append to --out (e.g. a second library) instead of replacing it")
    ap.add_argument("--search-traps", action="store_true")
    ap.add_argument("--label", default=None,
                    help="what library is being judged (default: its path and git commit)")
    args = ap.parse_args(argv)
    if args.search_traps:
        search_traps()
        return 0
    backends = args.backends or lcpfric.available_backends()
    warnings.simplefilter("ignore")
    results = {}
    for b in backends:
        cases = lemke_cases(args.quick, args.large) if b == "lemke" else \
            qp_cases(args.quick, args.large)
        print(f"{b}: {len(cases)} cases", file=sys.stderr, flush=True)
        results[b] = run_backend(b, cases, workers=args.workers)
    head = [
        "# Adversarial suite: no silent wrong answer at any scale",
        "",
        f"`python studies/adversarial.py{' --quick' if args.quick else ''}"
        f"{' --large' if args.large else ''}` — numpy {np.__version__}, scipy "
        f"{scipy.__version__}, lcpfric {lcpfric.__version__} "
        f"({args.label or library_label()}), Python {platform.python_version()}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}",
        "",
        "Each answer is judged by the independent checker of `tests/adversarial.py` on the "
        f"unit-scale problem: Lemke at {A.LEMKE_TOL:g} relative per row and variable, QP "
        f"backends at {A.QP_FACTOR:g} × their solve tolerance (tests/tolerances.py). "
        "*Missed* is an honest not-found; *of which no solution exists* are misses on "
        "problems proven to have none; *guaranteed misses* are not-found where theory "
        "(P-matrix, or copositive-plus and feasible) says Lemke must succeed.",
        "",
    ]
    lines = head + table(results)
    kinds = by_kind(results)
    if len(kinds) > 2:
        lines += ["", "Where the failures are (kind / scaling):", ""] + kinds
    lines += details(results, args.limit)
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.append and args.out.exists():
        first, rest = text.split("\n", 1)
        text = (args.out.read_text() + "\n## Another run: " + (args.label or library_label())
                + "\n" + rest)
    args.out.write_text(text)
    print(f"written to {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
