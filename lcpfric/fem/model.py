"""Several bodies and contact regions assembled into one :class:`~lcpfric.ContactProblem`.

:class:`ContactModel` condenses each body once onto all of its potential contact nodes (the
union over every region it takes part in), matches the regions node to node and assembles
``B``, ``A`` and the load terms as derived in :mod:`lcpfric.fem.contact`. Regions are stacked
in the order given: pairs ``0 … k₁−1`` are region 0, and so on; rigid unknowns are stacked
body by body in the order of ``bodies``, each body's in its ``rigid`` order.

Loads come as :class:`LoadPattern` s. :meth:`ContactModel.problem` takes one fixed preload
(the terms ``F_n, F_t, HF``) and any number of scaled patterns, which it combines with their
``scale`` into the single load direction the stepper follows (``dF_n, dF_t, dHF`` per unit
λ, so ``g = dr/dλ`` is exact, eq. (56)). The unscaled terms of every pattern are kept in
``problem.meta["patterns"]`` so that other ratios can be set with
:func:`dataclasses.replace` without condensing again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..problem import ContactProblem
from .condense import Condensed, condense
from .contact import PairGeometry, pair_nodes

__all__ = ["LoadPattern", "ContactModel"]


@dataclass(frozen=True)
class LoadPattern:
    """Loads (:class:`~lcpfric.fem.Pressure`, ``Traction``, ``NodalForce``, ``RigidForce``)
    applied together, multiplied by ``scale``."""

    loads: tuple
    scale: float = 1.0
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "loads", tuple(self.loads))


def _as_patterns(p) -> list[LoadPattern]:
    if p is None:
        return []
    if isinstance(p, LoadPattern):
        return [p]
    p = list(p)
    if all(isinstance(x, LoadPattern) for x in p):
        return p
    return [LoadPattern(p)]


class ContactModel:
    """Bodies, contact regions and their condensations (eq. (16)–(19), (25), (28)).

    Parameters
    ----------
    bodies : sequence of :class:`Body` with distinct names
    pairs : sequence of :class:`ContactPair`
    """

    def __init__(self, bodies, pairs):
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
            nm: condense(self.bodies[nm], np.concatenate(v)) for nm, v in used.items()}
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
        """``J^k``: forces on body ``name``'s contact dofs per unit ``Λ = (P, S_T)``."""
        c = self.condensed[name]
        pos = {int(n): j for j, n in enumerate(c.nodes)}
        J = np.zeros((2 * c.nodes.size, 2 * self.k))
        s = 0
        for r in self.regions:
            for side, nodes, sign in (("c", r.a, 1.0), ("t", r.b, -1.0)):
                owner = r.pair.contactor if side == "c" else r.pair.target
                if owner != name:
                    continue
                for i, nd in enumerate(nodes):
                    row = 2 * pos[int(nd)]
                    J[row:row + 2, s + i] = -sign * r.n[i]
                    J[row:row + 2, self.k + s + i] = sign * r.t[i]
            s += r.a.size
        return J

    # ------------------------------------------------------------------ assembly
    @property
    def beta(self) -> np.ndarray:
        return np.concatenate([r.beta for r in self.regions])

    @property
    def mu(self) -> np.ndarray:
        return np.concatenate([np.full(r.a.size, r.pair.mu) for r in self.regions])

    def flexibility(self) -> np.ndarray:
        """``B = Σ J^kᵀ B^k J^k`` (2k × 2k)."""
        B = sum(J.T @ self.condensed[nm].B @ J for nm, J in self.J.items())
        return 0.5 * (B + B.T)

    def rigid_maps(self) -> np.ndarray:
        """``A = −[J^kᵀ α^k_c]`` (2k × m)."""
        A = np.zeros((2 * self.k, self.m))
        for nm, sl in self.rigid_slices.items():
            A[:, sl] = -self.J[nm].T @ self.condensed[nm].alpha_c
        return A

    def load_vectors(self, pattern: LoadPattern) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per body, the nodal load vector and carrier forces of ``pattern`` (scale 1)."""
        return {nm: b.load_vector(pattern.loads) for nm, b in self.bodies.items()}

    def load_terms(self, pattern: LoadPattern) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(F_n, F_t, HF)`` of ``pattern`` at scale 1: ``Σ J^kᵀ T^k F_ext`` and
        ``HF_k = −(α^kᵀ F_ext + g^k)``."""
        names = {ld.body for ld in pattern.loads}
        unknown = names - set(self.bodies)
        if unknown:
            raise InputError(f"LoadPattern {pattern.name!r}: unknown bodies {sorted(unknown)}")
        rel, HF = np.zeros(2 * self.k), np.zeros(self.m)
        for nm, (f, g) in self.load_vectors(pattern).items():
            if nm in self.condensed:
                rel += self.J[nm].T @ self.condensed[nm].response(f)
            if nm in self.rigid_slices:
                HF[self.rigid_slices[nm]] = -self.condensed[nm].generalized(f, g)
        return rel[:self.k], rel[self.k:], HF

    def problem(self, preload=None, scaled=None, *, name: str = "") -> ContactProblem:
        """The :class:`~lcpfric.ContactProblem` with the fixed ``preload`` and the scaled
        patterns combined into one load direction (see the module docstring)."""
        k, B, A = self.k, self.flexibility(), self.rigid_maps()
        pre, scl = _as_patterns(preload), _as_patterns(scaled)
        terms = {}
        F_n, F_t, HF = np.zeros(k), np.zeros(k), np.zeros(self.m)
        for p in pre:
            fn, ft, hf = self.load_terms(p)
            F_n, F_t, HF = F_n + p.scale * fn, F_t + p.scale * ft, HF + p.scale * hf
        dF_n, dF_t, dHF = np.zeros(k), np.zeros(k), np.zeros(self.m)
        for j, p in enumerate(scl):
            fn, ft, hf = self.load_terms(p)
            terms[p.name or f"pattern{j}"] = dict(dF_n=fn, dF_t=ft, dHF=hf, scale=p.scale)
            dF_n, dF_t, dHF = dF_n + p.scale * fn, dF_t + p.scale * ft, dHF + p.scale * hf
        rigid = dict(A_n=A[:k], A_t=A[k:], HF=HF, dHF=dHF) if self.m else {}
        return ContactProblem(
            B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:], mu=self.mu,
            beta=self.beta, F_n=F_n, F_t=F_t, dF_n=dF_n, dF_t=dF_t, name=name,
            meta=dict(model=self, preload=pre, scaled=scl, patterns=terms,
                      regions=[r.pair.name or f"region{i}" for i, r in enumerate(self.regions)]),
            **rigid)
