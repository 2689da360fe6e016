"""The same physics in other units gives the same answers: solves, and whole load paths.

A change of the force unit multiplies every force by ``c`` (``P, S_T, HF, dHF``) and
divides the flexibility by it; a change of the length unit multiplies every displacement by
``l`` (``B``, the gaps ``beta`` and the load terms ``F_n, F_t, dF_n, dF_t``; the rigid-body
maps ``A`` of translations are numbers); a change of the unit of λ divides the load pattern
by ``a`` and multiplies the history by it. Each copy is built here from the fields of the
original, and its answers are mapped back and compared with the original's by code of this
module.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lcpfric import ContactProblem, follow, solve, springs
from lcpfric.testing import random_friction_problem


def in_units(p: ContactProblem, c: float = 1.0, l: float = 1.0, a: float = 1.0):
    """``p`` with forces × c, lengths × l and λ × a (module docstring)."""
    kw = dict(B_nn=p.B_nn * l / c, B_nt=p.B_nt * l / c, B_tn=p.B_tn * l / c,
              B_tt=p.B_tt * l / c, mu=p.mu, beta=p.beta * l, F_n=p.F_n * l, F_t=p.F_t * l,
              dF_n=p.dF_n * l / a, dF_t=p.dF_t * l / a)
    if p.m:
        kw.update(A_n=p.A_n, A_t=p.A_t, HF=p.HF * c, dHF=p.dHF * c / a)
    return ContactProblem(**kw)


def _random_m1():
    """A random problem with one free body (unequal μ), pulled tangentially."""
    p = random_friction_problem(12, np.linspace(0.1, 0.8, 12), m=1, seed=5)
    return dataclasses.replace(p, dF_t=np.random.default_rng(5).uniform(0.15, 0.3, p.k),
                               dHF=np.array([0.0]))


PROBLEMS = {
    "three_nodes": springs.three_nodes(),
    "block9": springs.block(9),
    "chain20": springs.chain(20, seed=1),
    "random_m1": _random_m1(),
}
UNITS = [(1e-8, 1.0, 1.0), (1e8, 1.0, 1.0), (1.0, 1e-8, 1.0), (1.0, 1e8, 1.0),
         (3e5, 2e-6, 1.0), (1.0, 1.0, 1e6), (7e-7, 4e4, 1e-3)]


@pytest.mark.parametrize("units", UNITS, ids=str)
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_a_path_is_the_same_in_any_units(name, units):
    """Events, statuses, loads and forces of a whole cycle agree with the original's: the
    loads to 1e-9 of the load amplitude, the forces to 1e-8 of their largest (both paths
    are exact up to round-off; the copy's data carry one rounding per entry and its
    events are found by ratio tests on the scaled values)."""
    c, l, a = units
    p = PROBLEMS[name]
    hist = [0.0, 1.0, -1.0, 1.0] if name != "block9" else [0.0, 0.8, -0.8, 0.8]
    ref = follow(p, hist)
    other = follow(in_units(p, c, l, a), [a * x for x in hist])
    assert [s.status for s in other.steps] == [s.status for s in ref.steps]
    assert [s.event.kind for s in other.steps] == [s.event.kind for s in ref.steps]
    np.testing.assert_allclose(other.loads / a, ref.loads, rtol=0, atol=1e-9)
    F = np.array([np.concatenate([s.P, s.S_T]) for s in ref.steps])
    F2 = np.array([np.concatenate([s.P, s.S_T]) for s in other.steps]) / c
    assert np.abs(F2 - F).max() <= 1e-8 * np.abs(F).max()


@pytest.mark.parametrize("units", UNITS, ids=str)
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_a_solve_is_the_same_in_any_units(name, units):
    c, l, a = units
    p = PROBLEMS[name]
    s, s2 = solve(p.lcp()), solve(in_units(p, c, l, a).lcp())
    assert s.found and s2.found
    assert s.iterations == s2.iterations  # the same pivots: Lemke pivots in scaled units
    f, f2 = p.forces(s), in_units(p, c, l, a).forces(s2)
    F, F2 = np.concatenate([f.P, f.S_T]), np.concatenate([f2.P, f2.S_T]) / c
    assert np.abs(F2 - F).max() <= 1e-10 * np.abs(F).max()  # direct solves: round-off
