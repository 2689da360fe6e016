"""Several bodies and contact regions assembled into one :class:`~lcpfric.ContactProblem`.

:class:`ContactModel` condenses each body once onto all of its potential contact nodes (the
union over every region it takes part in), matches the regions node to node and assembles
``B``, ``A`` and the load terms as derived in :mod:`lcpfric.fem.contact`. Regions are stacked
in the order given: pairs ``0 … k₁−1`` are region 0, and so on; rigid unknowns are stacked
body by body in the order of ``bodies``, each body's in its ``rigid`` order.

Loads come as :class:`LoadPattern` s: one fixed preload (the terms ``F_n, F_t, HF``) and any
number of scaled patterns, combined with their ``scale`` into the single load direction the
stepper follows (``dF_n, dF_t, dHF`` per unit λ, so ``g = dr/dλ`` is exact, eq. (56)).

* :meth:`ContactModel.problem` returns the :class:`~lcpfric.ContactProblem` alone;
* :meth:`ContactModel.build` returns a :class:`Built`: the problem, the model and the
  :class:`Loading` (the patterns, each scaled pattern's own terms at scale 1, so that other
  ratios can be set with :func:`dataclasses.replace` without condensing again, and each
  body's nodal load vectors), from which :meth:`Built.recover` gives the fields of a
  contact state (:mod:`lcpfric.fem.fields`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from ..problem import ContactProblem
from . import fields
from .condense import Condensed, condense
from .contact import PairGeometry, pair_nodes

__all__ = ["LoadPattern", "PatternTerms", "Loading", "Built", "ContactModel"]


@dataclass(frozen=True)
class LoadPattern:
    """Loads (:class:`~lcpfric.fem.Pressure`, ``Traction``, ``NodalForce``, ``RigidForce``)
    applied together, multiplied by ``scale``."""

    loads: tuple
    scale: float = 1.0
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "loads", tuple(self.loads))


@dataclass(frozen=True, eq=False)
class PatternTerms:
    """The LCP load terms of one pattern at scale 1: ``F_n, F_t = Σ J^kᵀ T^k F_ext`` and
    ``HF_k = −(α^kᵀ F_ext + g^k)`` (eq. (18), (19), (35)); ``scale`` is the pattern's."""

    F_n: np.ndarray
    F_t: np.ndarray
    HF: np.ndarray
    scale: float


@dataclass(frozen=True, eq=False)
class Loading:
    """The loads of one problem: the ``preload`` and ``scaled`` patterns, their own terms
    in the same order (``preload_terms``, ``scaled_terms``) and, per body, the nodal load
    vector of the preload (``f0``) and of the scaled patterns per unit λ (``df``), scales
    applied."""

    preload: tuple[LoadPattern, ...]
    scaled: tuple[LoadPattern, ...]
    preload_terms: tuple[PatternTerms, ...]
    scaled_terms: tuple[PatternTerms, ...]
    f0: dict[str, np.ndarray]
    df: dict[str, np.ndarray]

    @property
    def terms(self) -> dict[str, PatternTerms]:
        """The scaled patterns' terms by name (unnamed ones ``pattern0``, ``pattern1``, …)."""
        return {p.name or f"pattern{j}": t
                for j, (p, t) in enumerate(zip(self.scaled, self.scaled_terms, strict=True))}

    def external(self, body: str, load: float) -> np.ndarray:
        """The nodal load vector ``F₀ + λ ΔF`` of body ``body`` at load factor ``load``."""
        return self.f0[body] + load * self.df[body]


@dataclass(frozen=True, eq=False)
class Built:
    """A :class:`~lcpfric.ContactProblem` with the model and the loading it was built
    from (:meth:`ContactModel.build`)."""

    model: ContactModel
    problem: ContactProblem
    loading: Loading

    @property
    def patterns(self) -> dict:
        """Each scaled pattern's load terms per unit amplitude (its scale applied), by name
        (:attr:`Loading.terms`), as a :class:`~lcpfric.stepping.Pattern` for a
        :class:`~lcpfric.stepping.PatternHistory` that gives each its own amplitude. The
        fields of a state of such a history are not recovered by :meth:`recover`, which
        scales the patterns together."""
        from ..stepping import Pattern

        return {name: Pattern(t.scale * t.F_n, t.scale * t.F_t, t.scale * t.HF)
                for name, t in self.loading.terms.items()}

    @property
    def preload_problem(self) -> ContactProblem:
        """:attr:`problem` without its load pattern: the preload only, for a
        :class:`~lcpfric.stepping.PatternHistory` of :attr:`patterns`."""
        return self.problem.preload_only()

    @property
    def regions(self) -> dict[str, np.ndarray]:
        """Each contact region's name → its nodes' indices in the problem's node order (the
        regions in order, each region's contactor nodes in order)."""
        out, s = {}, 0
        for name, r in zip(self.model.region_names, self.model.regions, strict=True):
            out[name] = np.arange(s, s + r.a.size)
            s += r.a.size
        return out

    @property
    def measure(self) -> np.ndarray:
        """Each contact node's tributary measure (length; ring area in axisymmetry), in the
        problem's node order: a force over it is a traction (:func:`lcpfric.fem.tractions`)."""
        return np.concatenate([r.measure for r in self.model.regions])

    def recover(self, state, load: float | None = None, *,
                recovery: str = "lumped") -> fields.Fields:
        """The fields of every body at ``state`` (:meth:`ContactModel.recover`)."""
        return self.model.recover(state, self.loading, load, recovery=recovery)

    def export_vtu(self, result: fields.Fields, prefix: str) -> list[str]:
        """One VTU file per body (:func:`lcpfric.fem.fields.export_vtu`)."""
        return fields.export_vtu(self.model, result, prefix)


def _as_patterns(p) -> tuple[LoadPattern, ...]:
    if p is None:
        return ()
    if isinstance(p, LoadPattern):
        return (p,)
    p = tuple(p)
    if all(isinstance(x, LoadPattern) for x in p):
        return p
    return (LoadPattern(p),)


class ContactModel:
    """Bodies, contact regions and their condensations (eq. (16)–(19), (25), (28)).

    Parameters
    ----------
    bodies : sequence of :class:`Body` with distinct names
    pairs : sequence of :class:`ContactPair`
    factorization : ``"auto"`` (CHOLMOD when cvxopt is installed, else SuperLU),
        ``"cholmod"`` or ``"superlu"``: the sparse Cholesky of each body's condensation
        (:func:`~lcpfric.fem.condense.condense`)
    """

    def __init__(self, bodies, pairs, *, factorization: str = "auto"):
        self.bodies = {b.name: b for b in bodies}
        if len(self.bodies) != len(bodies):
            raise InputError("bodies: names must be distinct")
        if not pairs:
            raise InputError("pairs: no contact region given")
        for p in pairs:
            for nm in (p.contactor, p.target):
                if nm not in self.bodies:
                    raise InputError(f"ContactPair: unknown body {nm!r}")
        self.regions: list[PairGeometry] = [
            pair_nodes(self.bodies[p.contactor], self.bodies[p.target], p) for p in pairs]
        self.k = sum(r.a.size for r in self.regions)
        used: dict[str, list] = {}
        for r in self.regions:
            used.setdefault(r.pair.contactor, []).append(r.a)
            used.setdefault(r.pair.target, []).append(r.b)
        self.condensed: dict[str, Condensed] = {
            nm: condense(self.bodies[nm], np.concatenate(v), factorization=factorization)
            for nm, v in used.items()}
        self.J = {nm: self._jacobian(nm) for nm in self.condensed}
        self.rigid_slices, m = {}, 0
        for nm, b in self.bodies.items():
            if b.rigid:
                if nm not in self.condensed:
                    raise InputError(f"body {nm!r}: rigid unknowns but no contact")
                self.rigid_slices[nm] = slice(m, m + len(b.rigid))
                m += len(b.rigid)
        self.m = m

    def _jacobian(self, name: str) -> np.ndarray:
        """``J^k = [J_n, J_t]``: forces on body ``name``'s contact dofs (rows of its ``B``)
        per unit ``P`` (columns ``0 … k−1``) and ``S_T`` (columns ``k …``) of each pair."""
        c = self.condensed[name]
        m = c.local.size  # the rows of c.B, without forming it
        J_n, J_t = np.zeros((m, self.k)), np.zeros((m, self.k))
        s = 0
        for r in self.regions:
            cols = s + np.arange(r.a.size)[:, None]
            for owner, nodes, sign in ((r.pair.contactor, r.a, 1.0), (r.pair.target, r.b, -1.0)):
                if owner == name:
                    rows = c.rows(nodes)
                    J_n[rows, cols] = -sign * r.n
                    J_t[rows, cols] = sign * r.t
            s += r.a.size
        return np.hstack([J_n, J_t])

    # ------------------------------------------------------------------ assembly
    @property
    def beta(self) -> np.ndarray:
        return np.concatenate([r.beta for r in self.regions])

    @property
    def mu(self) -> np.ndarray:
        return np.concatenate([np.full(r.a.size, r.pair.mu) for r in self.regions])

    @property
    def region_names(self) -> list[str]:
        """Each region's ``ContactPair.name`` (``region0``, ``region1``, … when unnamed)."""
        return [r.pair.name or f"region{i}" for i, r in enumerate(self.regions)]

    def flexibility(self) -> np.ndarray:
        """``B = Σ J^kᵀ B^k J^k`` (on ``Λ = (P, S_T)``)."""
        B = np.zeros((2 * self.k, 2 * self.k))
        for nm, J in self.J.items():  # J is a signed selection: two entries per column
            Js = sp.csr_array(J)
            B += Js.T @ (Js.T @ self.condensed[nm].B).T  # Jᵀ B J with B symmetric
        return 0.5 * (B + B.T)

    def rigid_maps(self) -> np.ndarray:
        """``A = −[J^kᵀ α^k_c]`` (rows ``Λ``, one column block per body with rigid
        unknowns)."""
        blocks = [-self.J[nm].T @ self.condensed[nm].alpha_c for nm in self.rigid_slices]
        if blocks:
            return np.hstack(blocks)
        return np.zeros((next(iter(self.J.values())).shape[1], 0))

    def load_vectors(self, pattern: LoadPattern) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per body, the nodal load vector and carrier forces of ``pattern`` (scale 1)."""
        names = {ld.body for ld in pattern.loads}
        unknown = names - set(self.bodies)
        if unknown:
            raise InputError(f"LoadPattern {pattern.name!r}: unknown bodies {sorted(unknown)}")
        return {nm: b.load_vector(pattern.loads) for nm, b in self.bodies.items()}

    def _terms(self, vectors: dict, scale: float) -> PatternTerms:
        rel = sum(J.T @ self.condensed[nm].response(vectors[nm][0]) for nm, J in self.J.items())
        HF = np.zeros(self.m)
        for nm, sl in self.rigid_slices.items():
            HF[sl] = -self.condensed[nm].generalized(*vectors[nm])
        return PatternTerms(F_n=rel[:self.k], F_t=rel[self.k:], HF=HF, scale=scale)

    def _combined(self, terms) -> list[np.ndarray]:
        """``Σ scale · (F_n, F_t, HF)`` over ``terms`` (zero when there are none)."""
        zero = dict(F_n=np.zeros(self.k), F_t=np.zeros(self.k), HF=np.zeros(self.m))
        return [sum((t.scale * getattr(t, f) for t in terms), z) for f, z in zero.items()]

    def load_terms(self, pattern: LoadPattern) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(F_n, F_t, HF)`` of ``pattern`` at scale 1 (:class:`PatternTerms`)."""
        t = self._terms(self.load_vectors(pattern), pattern.scale)
        return t.F_n, t.F_t, t.HF

    def loading(self, preload=None, scaled=None) -> Loading:
        """The :class:`Loading` of the fixed ``preload`` and the ``scaled`` patterns (each a
        :class:`LoadPattern`, a sequence of them or a sequence of loads)."""
        pre, scl = _as_patterns(preload), _as_patterns(scaled)
        f0 = {nm: np.zeros(b.ndof) for nm, b in self.bodies.items()}
        df = {nm: np.zeros(b.ndof) for nm, b in self.bodies.items()}

        def own(group, total):  # each pattern's terms; its nodal loads added to ``total``
            out = []
            for p in group:
                vectors = self.load_vectors(p)
                for nm, (f, _) in vectors.items():
                    total[nm] += p.scale * f
                out.append(self._terms(vectors, p.scale))
            return out

        pre_terms, scl_terms = own(pre, f0), own(scl, df)
        return Loading(preload=pre, scaled=scl, preload_terms=tuple(pre_terms),
                       scaled_terms=tuple(scl_terms), f0=f0, df=df)

    def build(self, preload=None, scaled=None, *, name: str = "") -> Built:
        """The :class:`~lcpfric.ContactProblem` of the fixed ``preload`` and the scaled
        patterns combined into one load direction (module docstring), with its
        :class:`Loading` and this model."""
        loading = self.loading(preload, scaled)
        B, A, k = self.flexibility(), self.rigid_maps(), self.k
        F_n, F_t, HF = self._combined(loading.preload_terms)
        dF_n, dF_t, dHF = self._combined(loading.scaled_terms)
        rigid = dict(A_n=A[:k], A_t=A[k:], HF=HF, dHF=dHF) if self.m else {}
        problem = ContactProblem(
            B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:], mu=self.mu,
            beta=self.beta, F_n=F_n, F_t=F_t, dF_n=dF_n, dF_t=dF_t, name=name, **rigid)
        return Built(model=self, problem=problem, loading=loading)

    def problem(self, preload=None, scaled=None, *, name: str = "") -> ContactProblem:
        """The :class:`~lcpfric.ContactProblem` of :meth:`build` alone."""
        return self.build(preload, scaled, name=name).problem

    # ------------------------------------------------------------------ recovery
    def recover(self, state, loading: Loading, load: float | None = None, *,
                recovery: str = "lumped") -> fields.Fields:
        """The fields of every body at ``state`` (a :class:`~lcpfric.problem.ContactState`) under
        ``loading`` (:meth:`loading`, or :attr:`Built.loading`); ``load`` defaults to
        ``state.load``; the contact tractions by ``recovery``, ``"lumped"`` or
        ``"consistent"`` (:func:`lcpfric.fem.fields.tractions`)."""
        return fields.recover(self, state, loading, load, recovery=recovery)
