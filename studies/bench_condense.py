"""The condensation of Example 1's bodies: SuperLU against CHOLMOD, and CHOLMOD against two
yardsticks measured in the same run.

Run: ``python studies/bench_condense.py [--refine 4 10 20] [--repeat 5] [--out DIR]``:
prints the table; with ``--out`` also writes ``DIR/bench_condense.md``.

For each body of Example 1 on the mesh ``refine``, the CPU seconds (``time.process_time``,
one BLAS thread, the best of ``--repeat``) of :func:`lcpfric.fem.condense.condense` with
each factorization, followed by what a build asks of it: the load response ``T F`` (one
solve) and the flexibility ``B``.

Two yardsticks, measured in the same run:

- "one factorization": the supernodal factorization of the whole ordered stiffness (CHOLMOD,
  internal dofs first, contact dofs last: what the condensation itself factors) plus a
  triangular inverse (``dtrtri``) and a triangular product (``dlauum``) of an ``n_c × n_c``
  matrix: the BLAS-3 work the method cannot avoid. Above it, the condensation spends on the
  ordering, reading the factor out (``getfactor``) and assembling ``B``.
- "floor": a lower bound for any method that factors the internal dofs and works on the
  dense contact block with BLAS-3: the better of SuperLU's and CHOLMOD's factorization of
  the internal block ``K_ii`` alone, plus a dense Cholesky (``dpotrf``), ``dtrtri`` and
  ``dlauum`` of an ``n_c × n_c`` matrix. It leaves out the update of the contact block by the
  internal dofs, which no method has for free.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import scipy.sparse.linalg as spla
from benchtools import out_option, report
from scipy.linalg import lapack

import lcpfric.fem.model as model
from lcpfric.fem.condense import _Cholmod, _node_order, condense
from lcpfric.scenes.layer import layer
from lcpfric.threads import blas_limit


def bodies(refine: int) -> list[tuple]:
    """(body, contact nodes) of each body of Example 1 on mesh ``refine``."""
    seen = []
    real = model.condense

    def grab(body, nodes, **kw):
        seen.append((body, np.unique(nodes)))
        return real(body, nodes, **kw)

    model.condense = grab
    try:
        layer(refine=refine)
    finally:
        model.condense = real
    return seen


def best(fn, repeat: int, *args) -> float:
    out = np.inf
    for _ in range(repeat):
        t = time.process_time()
        fn(*args)
        out = min(out, time.process_time() - t)
    return out


def _build(body, nodes, factorization):
    c = condense(body, nodes, factorization=factorization)
    c.response(np.ones(body.ndof))
    return c.B


def yardsticks(body, nodes, repeat: int) -> tuple[float, float, int]:
    """("one factorization", "floor", n_c) of the module docstring for one body."""
    D, _ = body.restraint(avoid=nodes)
    free = np.ones(body.ndof, bool)
    free[D] = False
    cd = body.node_dofs(nodes).ravel()
    inner = free.copy()
    inner[cd] = False
    order = _node_order(body, np.flatnonzero(inner))
    c = cd[free[cd]]
    K = body.K[np.concatenate([order, c])][:, np.concatenate([order, c])].tocsc()
    Kii = K[:order.size, :order.size].tocsc()
    nc = c.size

    def superlu(A):
        spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))

    try:
        import cvxopt
        from cvxopt import cholmod

        def chol(A):
            _Cholmod(A, body.name, cvxopt, cholmod)
    except ImportError:
        chol = None
    G = np.random.default_rng(0).standard_normal((nc, nc))
    S = G @ G.T + nc * np.eye(nc)
    L0, _ = lapack.dpotrf(S, lower=1)

    def inverse():
        X, _ = lapack.dtrtri(L0, lower=1)
        lapack.dlauum(X, lower=1, overwrite_c=1)

    def dense():
        L, _ = lapack.dpotrf(S, lower=1)
        X, _ = lapack.dtrtri(L, lower=1, overwrite_c=1)
        lapack.dlauum(X, lower=1, overwrite_c=1)

    whole = best(chol, repeat, K) if chol else best(superlu, repeat, K)
    inner_only = min(best(superlu, repeat, Kii), best(chol, repeat, Kii) if chol else np.inf)
    return whole + best(inverse, repeat), inner_only + best(dense, repeat), nc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--refine", type=int, nargs="*", default=[4, 10, 20])
    ap.add_argument("--repeat", type=int, default=5)
    out_option(ap)
    args = ap.parse_args(argv)
    head = ("| refine | body | dofs | contact dofs | SuperLU s | CHOLMOD s | one "
            "factorization s | floor s | SuperLU / CHOLMOD | CHOLMOD / one factorization | "
            "CHOLMOD / floor |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]

    def row(refine, name, dofs, nc, lu, ch, one, fl):
        return (f"| {refine} | {name} | {dofs} | {nc} | {lu:.3f} | {ch:.3f} | {one:.3f} | "
                f"{fl:.3f} | {lu / ch:.2f} | {ch / one:.2f} | {ch / fl:.2f} |")

    with blas_limit(1):
        for refine in args.refine:
            total = np.zeros(4)
            for body, nodes in bodies(refine):
                lu = best(_build, args.repeat, body, nodes, "superlu")
                ch = best(_build, args.repeat, body, nodes, "cholmod")
                one, fl, nc = yardsticks(body, nodes, args.repeat)
                total += (lu, ch, one, fl)
                lines.append(row(refine, body.name, body.ndof, nc, lu, ch, one, fl))
                print(lines[-1], flush=True)
            lines.append(row(refine, "both", "", "", *total))
            print(lines[-1], flush=True)
    text = ("# Example 1: condensation, SuperLU against CHOLMOD and two yardsticks\n\n"
            f"Python {platform.python_version()}, {platform.machine()}, one BLAS thread, "
            f"CPU seconds, the best of {args.repeat}; each condensation followed by one "
            "load response and the flexibility B, as a build asks (studies/bench_condense.py "
            "says what the yardsticks are)\n\n" + "\n".join(lines) + "\n")
    return report(text, args.out, "bench_condense.md")


if __name__ == "__main__":
    raise SystemExit(main())
