"""Reading the Siconos test problems (lcpfric.io).

Independent checks: the sparse-block files against their dense twins, the CSparse files
against the 1-norm Siconos printed in their header and against what a Delassus operator must
be (symmetric, positive semidefinite), entries read by eye from the files, the counts and
ranges stated in the data folder's README, and synthetic files written here in Siconos'
layout from known matrices.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from lcpfric import LCP, ContactProblem, InputError
from lcpfric.io import ENV_VAR, data_dir, parse_siconos, read_siconos

_DIR = data_dir()
_MISSING = f"Siconos test data not found at {_DIR} (set {ENV_VAR} to its folder)"
FILES = sorted(_DIR.glob("*/*.dat")) if _DIR.is_dir() else []

# Siconos prints CSparse values with %g (6 significant digits: relative rounding ≤ 5e-6) and
# old sparse-block files with %e (7 digits); 5e-6 bounds the rounding of every file here.
ROUND = 5e-6


@pytest.fixture(scope="module")
def siconos():
    if not _DIR.is_dir():
        pytest.skip(_MISSING)
    return _DIR


def _header(path) -> list[int]:
    """The first integers of a file, read here without the library."""
    return [int(t) for t in path.read_text().split()[:4]]


# --------------------------------------------------------------------------- every file
@pytest.mark.parametrize(
    "path", FILES or [pytest.param(None, marks=pytest.mark.skip(reason=_MISSING))],
    ids=lambda p: p.name if p else "no-data",
)
def test_every_file_parses_with_consistent_sizes(path):
    head = _header(path)
    obj = read_siconos(path)
    raw = parse_siconos(path)
    if path.parent.name == "lcp":
        n, storage = head[0], head[1]
        assert isinstance(obj, LCP) and obj.n == n and obj.M.shape == (n, n)
        assert raw.mu is None
    else:
        dim, nc, storage = head[0], head[1], head[2]
        assert dim == 2
        assert isinstance(obj, ContactProblem) and obj.k == nc
        assert raw.matrix.shape == (2 * nc, 2 * nc) and raw.q.shape == (2 * nc,)
        assert raw.mu.shape == (nc,)
    assert raw.storage == storage
    assert obj.name == path.stem


def test_the_folder_matches_its_readme(siconos):
    # README: 20 LCPs with n = 2 … 40; FrictionContactProblem00* with 6 to 376 contacts;
    # all three storages occur.
    lcps = [parse_siconos(p) for p in sorted((siconos / "lcp").glob("*.dat"))]
    assert len(lcps) == 20
    sizes = [d.matrix.shape[0] for d in lcps]
    assert (min(sizes), max(sizes)) == (2, 40)
    fcp = [read_siconos(p) for p in sorted((siconos / "fc2d").glob("FrictionContact*.dat"))]
    assert (min(p.k for p in fcp), max(p.k for p in fcp)) == (6, 376)
    storages = {parse_siconos(p).storage for p in FILES}
    assert storages == {0, 1, 2}


def test_comments_after_the_data_are_kept(siconos):
    d = parse_siconos(siconos / "lcp" / "lcp_CPS_1.dat")
    assert d.comment.splitlines() == ["Remark 4.1.14 CPS 2009", "set of solution is z_1 + z_2 = 1"]
    assert np.array_equal(d.q, [-1.0, -1.0])  # the comment is not read as data
    prob = read_siconos(siconos / "fc2d" / "FrictionContactProblem00031.dat")
    assert prob.meta["comment"] == "1" and prob.meta["storage"] == 1


# --------------------------------------------------------------------------- storages
@pytest.mark.parametrize("name", ["lcp_deudeu", "lcp_ortiz", "lcp_trivial"])
def test_sparse_block_file_equals_its_dense_twin(siconos, name):
    dense = read_siconos(siconos / "lcp" / f"{name}.dat")
    block = read_siconos(siconos / "lcp" / f"{name}_block.dat")
    assert parse_siconos(siconos / "lcp" / f"{name}_block.dat").storage == 1
    # the entries are small integers, printed exactly in both files: exact equality
    assert np.array_equal(dense.M, block.M)
    assert np.array_equal(dense.r, block.r)


def test_dense_storage_is_column_major(siconos):
    # FC2D_SliderCrankLagrangian00000.dat prints its W line by line; the first line is
    # column 0 (NM_write_in_file writes matrix0[i + j size0] in order), and W is not exactly
    # symmetric there, so the two readings differ.
    W = parse_siconos(siconos / "fc2d" / "FC2D_SliderCrankLagrangian00000.dat").matrix
    assert W[1, 0] == -4.642665883420582986218506e02  # line 1, entry 2
    assert W[0, 1] == -4.642662921766745967033785e02  # line 2, entry 1
    assert W[0, 2] == -9.152908496264951736520743e02  # line 3, entry 1


def test_sparse_entries_read_by_eye(siconos):
    # fc2d_granularflowonwall_00667_00000.dat: "col 0: 0 : 856.713, 649 : -454.43",
    # "col 1: 1 : 2559.98, 648 : 454.43, 649 : 903.676". Row/column 2i is contact i's
    # normal, 2i+1 its tangent (from_fc2d), so 648/649 are contact 324.
    prob = read_siconos(siconos / "fc2d" / "fc2d_granularflowonwall_00667_00000.dat")
    assert prob.B_nn[0, 0] == 856.713 and prob.B_tt[0, 0] == 2559.98
    assert prob.B_tn[324, 0] == -454.43 and prob.B_nt[324, 0] == 454.43
    assert prob.B_tt[324, 0] == 903.676
    assert prob.B_nn[1, 0] == 0.0  # row 2 is absent from column 0


@pytest.mark.parametrize("name", ["fc2d_granularflowonwall_00667_00000",
                                  "fc2d_granularflowonwall_02020_00213"])
def test_sparse_files_hold_a_delassus_operator(siconos, name):
    path = siconos / "fc2d" / f"{name}.dat"
    text = path.read_text()
    d = parse_siconos(path)
    W, nc = d.matrix, int(text.split()[1])
    assert d.storage == 2 and W.shape == (2 * nc, 2 * nc)
    # the 1-norm CSparse computed before printing (header, %g): 6 digits of the sum of
    # values each rounded to 6 digits, so they agree to 2 × ROUND
    norm1 = float(re.search(r"1-norm: (\S+)", text).group(1))
    assert np.abs(W).sum(axis=0).max() == pytest.approx(norm1, rel=2 * ROUND)
    # symmetric: the same double prints to the same %g string, so exactly
    assert np.array_equal(W, W.T)
    # positive semidefinite up to the printing: |ΔW_ij| ≤ ROUND |W_ij| moves eigenvalues
    # by at most ‖ΔW‖₂ ≤ ROUND ‖W‖₁ (symmetric)
    lam_min = sla.eigsh(sp.csc_matrix(W), k=1, sigma=-1.0, which="LM",
                        return_eigenvectors=False)[0]
    assert lam_min >= -ROUND * norm1
    assert np.all(np.diag(W) > 0)
    # q and mu: lengths 2nc and nc; mu plausible for grains on a wall (0 < mu ≤ 1)
    assert d.q.shape == (2 * nc,) and d.mu.shape == (nc,)
    assert np.all((d.mu > 0) & (d.mu <= 1))


def test_other_friction_files_are_symmetric_psd(siconos):
    for path in sorted((siconos / "fc2d").glob("FrictionContactProblem*.dat")):
        W = parse_siconos(path).matrix
        norm1 = np.abs(W).sum(axis=0).max()
        # printed with %e (7 digits) or %.24e: symmetric and PSD to the printing (see ROUND)
        assert np.max(np.abs(W - W.T)) <= 2 * ROUND * np.abs(W).max(), path.name
        assert np.linalg.eigvalsh((W + W.T) / 2)[0] >= -ROUND * norm1, path.name


def test_slider_crank_delassus_is_singular(siconos):
    # README: "the slider-crank pair (2 contacts, singular W)"
    for path in sorted((siconos / "fc2d").glob("FC2D_Slider*.dat")):
        W = parse_siconos(path).matrix
        ev = np.linalg.eigvalsh((W + W.T) / 2)
        # singular to rounding: 1e-10 is far above double rounding (1e-16 × cond) and far
        # below any genuine eigenvalue ratio of a 4×4 mechanical operator
        assert abs(ev[0]) <= 1e-10 * ev[-1], path.name
        assert ev[0] >= -1e-10 * ev[-1]


# --------------------------------------------------------------------------- fc2d → problem
def test_fc2d_file_gives_a_contact_problem_with_mu_per_node(siconos):
    path = siconos / "fc2d" / "FrictionContactProblem00031.dat"
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    nc = int(lines[1])
    mu_file = np.array(lines[-2].split(), dtype=float)  # the last line is the comment "1"
    q_file = np.array(lines[-3].split(), dtype=float)
    prob = read_siconos(path)
    assert isinstance(prob, ContactProblem)
    assert prob.k == nc == 11 and prob.mu.shape == (nc,)
    assert np.array_equal(prob.mu, mu_file)
    assert np.array_equal(prob.beta, q_file[0::2]) and np.array_equal(prob.F_t, q_file[1::2])
    assert prob.lcp().n == 3 * nc


def test_the_largest_file_reads_fast(siconos):
    path = siconos / "fc2d" / "fc2d_granularflowonwall_02020_00213.dat"
    best = np.inf
    for _ in range(3):  # best of three: the timing of a shared machine is noisy
        t0 = time.perf_counter()
        parse_siconos(path)
        best = min(best, time.perf_counter() - t0)
    assert best < 1.0  # the requirement: the 800 kB, 2020-contact file in under a second


# --------------------------------------------------------------------------- synthetic files
def _lcp_dense_text(M, q):
    n = len(q)
    body = "\n".join(" ".join(repr(float(v)) for v in M[:, j]) for j in range(n))
    return f"{n}\n0\n{n}\n{n}\n{n}\t{n}\n{body}\n" + " ".join(map(repr, map(float, q))) + "\n"


def _csparse_text(M, triplet):
    m, n = M.shape
    head = "CSparse Version 3.1.9, May 4, 2016.  Copyright (c) Timothy A. Davis, 2006-2016\n"
    if triplet:  # one entry split in two, summed on reading
        ij = [(i, j) for j in range(n) for i in range(m) if M[i, j]]
        lines = [f"    {i} {j} : {float(M[i, j])!r}" for i, j in ij[1:]]
        i0, j0 = ij[0]
        lines += [f"    {i0} {j0} : {float(M[i0, j0]) / 2!r}"] * 2
        return (f"1\n{head}triplet: {m}-by-{n}, nzmax: {len(lines)} nnz: {len(lines)}\n"
                + "\n".join(lines) + "\n")
    lines, p = [], 0
    for j in range(n):
        rows = np.flatnonzero(M[:, j])
        lines.append(f"    col {j} : locations {p} to {p + len(rows) - 1}")
        lines += [f"      {i} : {float(M[i, j])!r}" for i in rows]
        p += len(rows)
    return f"2\n{head}{m}-by-{n}, nzmax: {p} nnz: {p}, 1-norm: 0\n" + "\n".join(lines) + "\n"


@pytest.mark.parametrize("triplet", [True, False], ids=["triplet", "csc"])
def test_synthetic_csparse_file_reads_back(tmp_path, triplet):
    rng = np.random.default_rng(7)
    W = rng.standard_normal((6, 6)) * (rng.random((6, 6)) < 0.4)
    W[:, 3] = 0.0  # an empty column ("locations p to p-1")
    W[0, 0] = 0.75  # halves exactly, so the split triplet entry sums back exactly
    q, mu = rng.standard_normal(6), [0.1, 0.2, 0.3]
    text = (f"2\n3\n2\n6\n6\n{_csparse_text(W, triplet)}"
            + " ".join(repr(float(v)) for v in q) + "\n"
            + " ".join(map(repr, mu)) + "\n# a note\n")
    path = tmp_path / "fc2d_synthetic.dat"
    path.write_text(text)
    d = parse_siconos(path)
    assert np.array_equal(d.matrix, W) and np.array_equal(d.q, q)
    assert np.array_equal(d.mu, mu) and d.comment == "# a note"


def test_ambiguous_header_needs_kind(tmp_path):
    # an fc2d file with one contact in sparse storage starts "2 1 2 2 2", which also reads
    # as an LCP of size 2 in sparse-block storage
    W = np.array([[2.0, 0.5], [0.5, 1.0]])
    path = tmp_path / "problem.dat"
    path.write_text(f"2\n1\n2\n2\n2\n{_csparse_text(W, False)}1.0 -2.0\n0.3\n")
    with pytest.raises(InputError, match="kind="):
        parse_siconos(path)
    prob = read_siconos(path, kind="fc2d")
    assert prob.k == 1 and prob.B_nt[0, 0] == 0.5 and prob.mu[0] == 0.3


# --------------------------------------------------------------------------- malformed files
M4 = np.array([[3.0, 1.0, 0, 0], [-1, 2, 1, 0], [0, 1, 3, -1], [0, 0, 1, 2]])
Q4 = np.array([-2.0, 1, -1, 1])


def test_synthetic_dense_file_reads_back(tmp_path):
    path = tmp_path / "lcp_x.dat"
    path.write_text(_lcp_dense_text(M4, Q4))
    lcp = read_siconos(path)
    assert np.array_equal(lcp.M, M4) and np.array_equal(lcp.r, Q4)


def _mangle(text, kind):
    if kind == "truncated":
        return text[: text.rstrip().rfind(" ")]  # drop the last q value
    if kind == "storage":
        return text.replace("\n0\n", "\n7\n", 1)
    if kind == "sizes":
        return text.replace("4\t4", "4\t3", 1)
    if kind == "word":
        return text.replace("-1.0", "minus-one", 1)
    if kind == "nan":
        return text.replace("-1.0", "nan", 1)
    raise AssertionError(kind)


@pytest.mark.parametrize("kind, message", [
    ("truncated", "truncated: q"), ("storage", "storage type"), ("sizes", "repeat"),
    ("word", "unreadable"), ("nan", "non-finite"),
])
def test_malformed_dense_file_gives_input_error(tmp_path, kind, message):
    path = tmp_path / "lcp_bad.dat"
    path.write_text(_mangle(_lcp_dense_text(M4, Q4), kind))
    with pytest.raises(InputError, match=message) as err:
        read_siconos(path, kind="lcp")
    assert "lcp_bad.dat" in str(err.value)


def test_malformed_block_file_gives_input_error(siconos, tmp_path):
    good = (siconos / "lcp" / "lcp_ortiz_block.dat").read_text()
    cases = {
        "renumbered": (good.replace("\n3\n ", "\n5\n ", 1), "block 3 is numbered 5"),
        "pointers": (good.replace("0\t2\t4\t", "0\t3\t4\t", 1), "appears twice"),
        "cut": (good[: good.index("\n2\n ")], "truncated: sparse-block: blocks"),
    }
    for name, (text, message) in cases.items():
        path = tmp_path / f"lcp_{name}.dat"
        path.write_text(text)
        with pytest.raises(InputError, match=message):
            read_siconos(path)


def test_malformed_sparse_file_gives_input_error(siconos, tmp_path):
    good = (siconos / "fc2d" / "fc2d_granularflowonwall_00667_00000.dat").read_text()
    cases = {
        "cut": (good[: len(good) // 2], "truncated: sparse entries"),
        "pointers": (good.replace("locations 2 to 4", "locations 2 to 3", 1), "inconsistent"),
        "size": (good.replace("1334-by-1334", "1334-by-1333", 1), "differs"),
        "dimension": ("3" + good[1:], "only 2D"),
    }
    for name, (text, message) in cases.items():
        path = tmp_path / f"fc2d_{name}.dat"
        path.write_text(text)
        with pytest.raises(InputError, match=message):
            read_siconos(path, kind="fc2d")


def test_missing_file_gives_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        read_siconos(tmp_path / "absent.dat", kind="lcp")


# --------------------------------------------------------------------------- data_dir
def test_data_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    assert data_dir() == tmp_path.resolve()
    monkeypatch.delenv(ENV_VAR)
    d = data_dir()
    assert d.is_absolute() and d.parts[-3:] == ("tests", "data", "siconos")
    assert d == (Path(__file__).resolve().parent / "data" / "siconos")  # the suite's own copy
