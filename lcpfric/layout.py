"""The layout of the LCP of eq. (43): what each entry of ``w`` and ``z`` means.

This module is the one place that knows it. ``w`` and ``z`` are five blocks each, the
complementary partners at the same positions::

    w = [ P,    T+,    D_T−,  q+,  q− ]      k, k, k, m, m entries
    z = [ D_n,  D_T+,  T−,    V+,  V− ]

with ``S_T = T+ − μP`` (so ``T− = μP − S_T``), ``D_T = D_T+ − D_T−`` and ``q = q+ − q−``
(paper eq. (28)–(36)). Each contact node i owns the three pairs ``P⊥D_n``, ``T+⊥D_T+`` and
``D_T−⊥T−`` at positions ``i``, ``k + i``, ``2k + i``; the rigid-body pairs ``q±⊥V±`` belong
to no node.

A :class:`Layout` holds the sizes and, for an LCP of a :class:`~lcpfric.ContactProblem`,
its physical data ``μ``, ``B`` (flexibility) and ``A`` (rigid-body maps). It gives

* the named slices of the blocks (:attr:`Layout.P` … :attr:`Layout.V_minus`) and the
  readable name of an index (:meth:`Layout.label`);
* the two maps between ``(w, z)`` and the physical quantities: :meth:`Layout.forces` and
  :meth:`Layout.point` (with :meth:`Layout.canonical` for values known on a basis);
* the one table between a node's contact status and the basic variables of its three pairs
  (:data:`BASIC`; :meth:`Layout.basis`, :meth:`Layout.statuses`, :meth:`Layout.with_node`);
* the physical units of rows and columns (:meth:`Layout.units`), in which the certificate
  judges (and states the contact conditions node by node,
  :func:`lcpfric.certificate.contact_residuals`).

Status of a node and its basis (``True``: the ``w`` of the pair is basic)

============ ===== ===== ======= ===========================================================
status        P     T+    D_T−    meaning
============ ===== ===== ======= ===========================================================
open          –     T+    D_T−    ``D_n`` basic; ``T± = 0``, the free ``D_T`` held by ``D_T−``
stick         P     T+    –       ``|S_T| ≤ μP``, ``D_T± = 0``
slip+         P     –     –       ``D_T+ > 0`` basic, ``T+ = 0``: ``S_T = −μP``
slip−         P     T+    D_T−    ``D_T− > 0`` basic, ``T− = 0``: ``S_T = +μP``
============ ===== ===== ======= ===========================================================

An open node has a second basis, every ``z`` basic (:data:`OPEN_Z`: ``D_T`` in ``D_T+``).
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .scaling import Equilibration

__all__ = ["Layout", "NodeStatus", "Forces", "BASIC", "OPEN_Z"]


class NodeStatus(enum.Enum):
    """Contact status of one node."""

    OPEN = "open"
    STICK = "stick"
    SLIP_PLUS = "slip+"
    SLIP_MINUS = "slip-"

    def __str__(self) -> str:
        return self.value

    @property
    def closed(self) -> bool:
        return self is not NodeStatus.OPEN


#: ``(P, T+, D_T−)`` basic, per status (the table of the module docstring).
BASIC: dict[NodeStatus, tuple[bool, bool, bool]] = {
    NodeStatus.OPEN: (False, True, True),
    NodeStatus.STICK: (True, True, False),
    NodeStatus.SLIP_PLUS: (True, False, False),
    NodeStatus.SLIP_MINUS: (True, True, True),
}
#: The other basis of an open node: every ``z`` of its pairs basic.
OPEN_Z = (False, False, False)
#: The statuses in a fixed order, and :data:`BASIC` as a (4, 3) array in that order.
ORDER = (NodeStatus.OPEN, NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)
BITS = np.array([BASIC[s] for s in ORDER])

W_NAMES = ("P", "T+", "D_T-", "q+", "q-")
Z_NAMES = ("D_n", "D_T+", "T-", "V+", "V-")


@dataclass(frozen=True)
class Forces:
    """Per-node quantities of a solution (length k; ``q``: m), signs as in
    docs/formulation.md §1.

    Attributes
    ----------
    P, S_T
        normal and tangential contact force, totals at the end of the step (force);
        ``P ≥ 0`` compresses, ``|S_T| ≤ μP``
    D_n
        the normal gap after the step (length), ``≥ 0``
    D_T
        relative tangential displacement during the step (length); a slip opposes ``S_T``:
        ``S_T D_T ≤ 0``
    q
        rigid-body displacement increments of the bodies held by contact only
    T_plus, T_minus
        the cone's slacks ``μP ± S_T`` (force)
    D_T_plus, D_T_minus
        the split ``D_T = D_T+ − D_T−`` (length)
    """

    P: np.ndarray
    S_T: np.ndarray
    D_n: np.ndarray
    D_T: np.ndarray
    q: np.ndarray
    T_plus: np.ndarray
    T_minus: np.ndarray
    D_T_plus: np.ndarray
    D_T_minus: np.ndarray


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Layout:
    """The structure of an LCP of eq. (43) with ``k`` contact nodes and ``m`` rigid-body
    unknowns (module docstring).

    Parameters
    ----------
    k, m : int
    mu : (k,) array, optional
        Friction coefficients (zero when not given).
    B : (2k, 2k) array, optional
        The flexibility ``[[B_nn, B_nt], [B_tn, B_tt]]``; with it the layout knows the
        physical units (:meth:`units`) and the contact conditions.
    A : (2k, m) array, optional
        The rigid-body maps ``[A_n; A_t]``.
    """

    k: int
    m: int = 0
    mu: np.ndarray | None = field(default=None, repr=False)
    B: np.ndarray | None = field(default=None, repr=False)
    A: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        k, m = int(self.k), int(self.m)
        if k < 0 or m < 0:
            raise InputError(f"layout: sizes must be ≥ 0, got k={k}, m={m}")
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "mu", _frozen(np.zeros(k) if self.mu is None else
                                               np.broadcast_to(self.mu, (k,))))
        if self.B is not None:
            B = _frozen(self.B)
            if B.shape != (2 * k, 2 * k):
                raise InputError(f"layout: B must be {2 * k}×{2 * k}, got {B.shape}")
            object.__setattr__(self, "B", B)
        A = np.zeros((2 * k, m)) if self.A is None else self.A
        A = _frozen(A)
        if A.shape != (2 * k, m):
            raise InputError(f"layout: A must be {2 * k}×{m}, got {A.shape}")
        object.__setattr__(self, "A", A)
        starts = (0, k, 2 * k, 3 * k, 3 * k + m, 3 * k + 2 * m)
        object.__setattr__(self, "_slices", tuple(slice(starts[i], starts[i + 1])
                                                  for i in range(5))
                           + (slice(0, 3 * k), slice(0, 2 * k)))

    # ------------------------------------------------------------------ sizes and slices
    @property
    def n(self) -> int:
        """Size of ``w`` and ``z``: ``3k + 2m``."""
        return 3 * self.k + 2 * self.m

    def sizes_only(self) -> Layout:
        """The same layout without its physical data (its LCP is then judged in the
        matrix's own equilibrated units)."""
        return Layout(self.k, self.m)

    @property
    def physical(self) -> bool:
        """Whether the layout carries the flexibility (an LCP of a ContactProblem)."""
        return self.B is not None

    # the blocks of w, and of z at the same positions (the complementary partners)
    P = D_n = property(lambda self: self._slices[0], doc="Slice of ``P`` (w) / ``D_n`` (z).")
    T_plus = D_T_plus = property(lambda self: self._slices[1],
                                 doc="Slice of ``T+`` (w) / ``D_T+`` (z).")
    D_T_minus = T_minus = property(lambda self: self._slices[2],
                                   doc="Slice of ``D_T−`` (w) / ``T−`` (z).")
    q_plus = V_plus = property(lambda self: self._slices[3],
                               doc="Slice of ``q+`` (w) / ``V+`` (z).")
    q_minus = V_minus = property(lambda self: self._slices[4],
                                 doc="Slice of ``q−`` (w) / ``V−`` (z).")

    @property
    def contact(self) -> slice:
        """The ``3k`` entries of the nodes' pairs (``P, T+, D_T−`` / ``D_n, D_T+, T−``)."""
        return self._slices[5]

    @property
    def rigid(self) -> slice:
        """The ``2m`` entries of the rigid-body pairs."""
        return slice(3 * self.k, self.n)

    @property
    def displacements(self) -> slice:
        """The ``2k`` rows ``D_n, D_T+`` (and columns ``P, T+``): per node, normal then
        tangential, the order of ``B``."""
        return self._slices[6]

    def by_pair(self, v) -> np.ndarray:
        """The ``3k`` node entries of ``v`` as a (3, k) array: row 0 the ``P``/``D_n``
        pairs, row 1 ``T+``/``D_T+``, row 2 ``D_T−``/``T−`` (a view where ``v`` allows)."""
        return np.asarray(v)[self._slices[5]].reshape(3, self.k)

    def node_of(self, i: int) -> int | None:
        """The node whose pair is at index ``i``, or None for a rigid-body pair."""
        return int(i) % self.k if i < 3 * self.k else None

    def pairs_of(self, nodes) -> np.ndarray:
        """The indices of the three pairs of each of ``nodes``, node by node: ``[P, T+, D_T−]``
        of the first node, then of the next …"""
        nodes = np.asarray(nodes, dtype=np.int64)
        return (nodes[:, None] + self.k * np.arange(3)[None, :]).ravel()

    def label(self, i: int, of: str = "w") -> str:
        """A readable name such as ``'P[3]'`` or ``'D_T+[0]'`` for index ``i``."""
        names = W_NAMES if of == "w" else Z_NAMES
        for b in range(5):
            s = self._slices[b]
            if s.start <= i < s.stop:
                return f"{names[b]}[{i - s.start}]"
        raise IndexError(i)

    def kind(self, i: int, of: str = "w") -> str:  # the block name: 'P', 'T-', …
        return self.label(i, of).split("[")[0]

    # ------------------------------------------------------------------ physical data
    # the flexibility's blocks (k × k) and the rigid-body maps (k × m)
    B_nn = property(lambda self: self._B(0, 0), doc="``B_nn``: normal per normal force.")
    B_nt = property(lambda self: self._B(0, 1), doc="``B_nt``: normal per tangential force.")
    B_tn = property(lambda self: self._B(1, 0), doc="``B_tn``: tangential per normal force.")
    B_tt = property(lambda self: self._B(1, 1), doc="``B_tt``: tangential per tangential.")
    A_n = property(lambda self: self.A[:self.k], doc="``A_n``: normal per rigid unknown.")
    A_t = property(lambda self: self.A[self.k:], doc="``A_t``: tangential per rigid unknown.")

    def _B(self, i: int, j: int) -> np.ndarray:
        if self.B is None:
            raise InputError("layout: no flexibility B (this LCP does not come from a "
                             "ContactProblem)")
        k = self.k
        return self.B[i * k:(i + 1) * k, j * k:(j + 1) * k]

    @functools.cached_property
    def flexibility(self) -> np.ndarray:
        """Each node's flexibility ``b_i = max(|B_nn,ii|, |B_tt,ii|)`` (displacement per unit
        force; a node with none gets the largest), or ones without ``B``."""
        if self.B is None:
            return np.ones(self.k)
        d = np.abs(np.diag(self.B))
        b = np.maximum(d[:self.k], d[self.k:])
        top = float(b.max(initial=0.0))
        return np.where(b > 0, b, top if top > 0 else 1.0)

    def rhs(self, gap, F_t, HF) -> np.ndarray:
        """``r`` of eq. (44) from its physical parts: the gap terms (``β + F_n``, or the
        state's gaps), the tangential terms and ``Hᵀ F`` of the rigid bodies."""
        return np.concatenate([gap, F_t, np.zeros(self.k), HF, -np.asarray(HF)])

    def rhs_parts(self, r) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(gap, F_t, HF)`` of ``r`` (:meth:`rhs` inverted; its ``T−`` and ``V−`` blocks
        are implied)."""
        r = np.asarray(r)
        return r[self.P], r[self.T_plus], r[self.q_plus]

    def is_rhs(self, r, rtol: float = 1e-14) -> bool:
        """Whether ``r`` has the form of eq. (44): a zero ``T−`` block and ``V− = −V+``
        (relative to ``r``'s own size)."""
        r = np.asarray(r)
        big = float(np.max(np.abs(r), initial=0.0))
        Vp, Vm = r[self.V_plus], r[self.V_minus]
        return (np.max(np.abs(r[self.T_minus]), initial=0.0) <= rtol * big
                and np.max(np.abs(Vp + Vm), initial=0.0)
                <= rtol * float(np.max(np.abs(Vp), initial=0.0)))

    # ------------------------------------------------------------------ (w, z) ↔ physics
    def _check(self, w, z) -> tuple[np.ndarray, np.ndarray]:
        w, z = np.asarray(w, dtype=float), np.asarray(z, dtype=float)
        if w.shape != (self.n,) or z.shape != (self.n,):
            raise InputError(f"solution: w and z of length {self.n} expected for this "
                             f"layout (k = {self.k}, m = {self.m}), got {w.shape} and "
                             f"{z.shape}")
        return w, z

    def forces(self, w, z) -> Forces:
        """The physical quantities of ``(w, z)``: ``P, S_T, D_n, D_T, q`` and the pieces."""
        w, z = self._check(w, z)
        P, Tp, DTm = w[self.P], w[self.T_plus], w[self.D_T_minus]
        Dn, DTp, Tm = z[self.D_n], z[self.D_T_plus], z[self.T_minus]
        return Forces(P=P, S_T=Tp - self.mu * P, D_n=Dn, D_T=DTp - DTm,
                      q=w[self.q_plus] - w[self.q_minus], T_plus=Tp, T_minus=Tm,
                      D_T_plus=DTp, D_T_minus=DTm)

    def slip(self, w, z) -> np.ndarray:  # D_T = D_T+ − D_T−
        return np.asarray(z)[self.D_T_plus] - np.asarray(w)[self.D_T_minus]

    def point(self, P, S_T, D_n, D_T=None, q=None) -> tuple[np.ndarray, np.ndarray]:
        """``(w, z)`` of the physical values (:meth:`forces` inverted), with the split
        members canonical: ``D_T± = max(±D_T, 0)``, ``q± = max(±q, 0)``, ``V± = 0``;
        negative entries (round-off of an inexact state) are set to zero."""
        k, m, mu = self.k, self.m, self.mu
        P, S_T = np.asarray(P, float), np.asarray(S_T, float)
        DT = np.zeros(k) if D_T is None else np.asarray(D_T, float)
        q = np.zeros(m) if q is None else np.asarray(q, float)
        w = np.concatenate([P, S_T + mu * P, np.maximum(-DT, 0.0), np.maximum(q, 0.0),
                            np.maximum(-q, 0.0)])
        z = np.concatenate([D_n, np.maximum(DT, 0.0), mu * P - S_T, np.zeros(2 * m)])
        return np.maximum(w, 0.0), np.maximum(z, 0.0)

    def canonical(self, basis, w, z) -> tuple[np.ndarray, np.ndarray]:
        """``(w, z)`` (values on the complementary ``basis``, modified in place and returned)
        with the pairs that carry no sign written canonically: at open nodes ``T± = 0`` and
        ``D_T± = max(±D_T, 0)``; ``q± = max(±q, 0)`` and ``V± = 0``."""
        op = ~np.asarray(basis, bool)[self.P]
        DT = self.slip(w, z)
        w[self.T_plus][op] = 0.0
        z[self.T_minus][op] = 0.0
        z[self.D_T_plus][op] = np.maximum(DT[op], 0.0)
        w[self.D_T_minus][op] = np.maximum(-DT[op], 0.0)
        if self.m:
            q = w[self.q_plus] - w[self.q_minus]
            w[self.q_plus], w[self.q_minus] = np.maximum(q, 0.0), np.maximum(-q, 0.0)
            z[self.rigid] = 0.0
        return w, z

    def rates(self, w, z) -> np.ndarray:
        """``(P', S_T', D_n', D_T', q')`` stacked, from rates ``(w', z')`` of the variables."""
        f = self.forces(w, z)
        return np.concatenate([f.P, f.S_T, f.D_n, f.D_T, f.q])

    def rate_units(self, units: Equilibration) -> np.ndarray:
        """The units of :meth:`rates`' entries, from the LCP's ``units``."""
        return np.concatenate([units.dw[self.displacements], units.dz[self.displacements],
                               units.dw[self.q_plus]])

    # ------------------------------------------------------------------ status ↔ basis
    def basis(self, statuses, q_sign=None) -> np.ndarray:
        """The complementary basis of node ``statuses`` (NodeStatus, or indices into
        :data:`ORDER`, one per node) with ``q+`` basic where ``q_sign ≥ 0`` (default
        everywhere), else ``q−``; ``V∓`` the partners."""
        codes = statuses  # codes already: the hot path of the rate problem and the crash
        if not (isinstance(statuses, np.ndarray) and statuses.dtype.kind in "iu"):
            codes = np.asarray([ORDER.index(s) if isinstance(s, NodeStatus) else s
                                for s in statuses], dtype=np.int64)
        b = np.zeros(self.n, bool)
        b[self.contact] = BITS[codes].T.ravel()
        if self.m:
            pos = np.ones(self.m, bool) if q_sign is None else np.asarray(q_sign) >= 0
            b[self.q_plus], b[self.q_minus] = pos, ~pos
        return b

    def statuses(self, basis) -> tuple[NodeStatus, ...]:
        """The status of each node a complementary basis implies (either basis of an open
        node is open)."""
        P, Tp, DTm = self.by_pair(np.asarray(basis, bool))
        code = np.where(~P, 0, np.where(~Tp, 2, np.where(DTm, 3, 1)))
        return tuple(ORDER[c] for c in code.tolist())

    def with_node(self, basis, i: int, status: NodeStatus, bits=None) -> np.ndarray:
        """A copy of ``basis`` with node ``i`` in ``status`` (or the given ``(P, T+, D_T−)``
        ``bits``)."""
        b = np.array(basis, bool)
        b[self.pairs_of([i])] = BASIC[status] if bits is None else bits
        return b

    def signed(self, basis) -> np.ndarray:
        """Indices whose basic value must stay ≥ 0: ``P`` or ``D_n`` of every node, and the
        tangential pairs of closed nodes; the pairs of open nodes' ``D_T`` and the
        rigid-body pairs carry no sign."""
        b = np.asarray(basis, bool)
        mask = np.zeros(self.n, bool)
        mask[self.P] = True
        mask[self.T_plus] = b[self.P]
        mask[self.D_T_minus] = b[self.P]
        return mask

    # ------------------------------------------------------------------ units and residuals
    @functools.cached_property
    def _units(self) -> Equilibration:
        k, m = self.k, self.m
        b = self.flexibility
        a = np.abs(self.A).max(axis=0) if m else np.zeros(0)
        a = np.where(a > 0, a, 1.0)
        ones = np.ones(k)
        top = float(b.max())
        dw = np.concatenate([ones, ones, b, top / a, top / a])
        dz = np.concatenate([b, b, ones, a, a])
        zero = np.zeros(self.n, dtype=np.int64)
        return Equilibration(dz, dw, zero, zero.copy(), 1)

    def units(self) -> Equilibration:
        """Physical units of the LCP's rows and columns for a force unit of 1: forces 1, the
        displacements at node i its :attr:`flexibility`, a rigid-body unknown ``q_j`` the
        largest flexibility over its largest ``|A_ij|`` (its equilibrium rows: that
        ``|A_ij|``); one component. They change with the units of force and length as the
        quantities do, as the certificate and the stepper need (:mod:`lcpfric.certificate`)."""
        if self.B is None:
            raise InputError("layout: physical units need the flexibility B")
        return self._units
