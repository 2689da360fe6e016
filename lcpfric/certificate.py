"""The certificate: when a claimed solution of ``z = M w + r`` counts as found.

This page is the definition; everything that decides ``found`` (``Solution.found``, the
Lemke backend's restarts, the QP backends' fixed points, the stepper's steps) calls it.

Scales. The LCP keeps its solutions under every change of units ``M' = R M C``, ``r' = R r``
(``R``, ``C`` positive diagonal: ``w' = C⁻¹ w``, ``z' = R z``), so nothing may be judged in
absolute terms. Two scales, both of which change with the units exactly as ``z`` and ``w``
do:

* the **problem's scales** ``s_z = σ d_z`` of each row and ``s_w = σ d_w`` of each column:
  ``d_z``, ``d_w`` the units of the LCP's rows and columns (:attr:`LCP.units`: for an LCP
  of a :class:`~lcpfric.ContactProblem` the physical ones, a force unit for forces and each
  node's flexibility for its displacements; for any other LCP the covariant equilibration
  of ``M``, :mod:`lcpfric.scaling`) and ``σ``, per connected component, the size of the
  claimed solution ``max |w_j| / d_w,j`` in those units, kept between ``10⁻⁴`` and 1 times
  the size of the data ``max |r_i| / d_z,i``. A solution is often much smaller than the
  data suggest (a row of many terms, such as the equilibrium of a body on k nodes, carries
  k forces: 178 times on Example 1); a claimed solution can make the scale smaller than the
  data's, never larger, and not by more than ``10⁴`` (below that its size is taken for the
  round-off of a zero solution, whose entries would otherwise be judged against
  themselves);
* the **row's own terms** ``T_i = Σ_j |M_ij| |w_j| + |r_i|`` (Oettli & Prager): a value of
  ``z_i`` below ``tol·T_i`` is what perturbing every entry of row ``i`` of ``M`` and ``r`` by
  a relative ``tol`` can produce, so it is zero as far as the data can tell.

With ``Z_i = max(s_z,i, T_i)`` the scale of row ``i``, a value ``z_i`` is measured as
``z_i / Z_i``, and a value ``w_j`` as ``min(|w_j| / s_w,j, |w_j| max_i |M_ij| / Z_i)``: small
when it is small against the problem's scale of ``w_j``, or when what it contributes to every
row is small against that row's scale (then zeroing it is a perturbation of the data within
``tol``). The four measures, each a maximum over the indices (0 where nothing is violated):

``w_negative``     a negative ``w_j``;
``z_negative``     a negative ``z_i``;
``complementary``  ``min`` of the two measures where both ``w_j`` and ``z_j`` are positive;
``consistent``     ``|z_i − (M w + r)_i| / Z_i``, when the backend reports its own ``z``.

``relative`` is their maximum, and ``found`` means ``relative ≤ tol``: the point is, within
a relative ``tol`` of every entry of the data or of the problem's own scales, an exact
solution. There is no absolute floor, so the decision is the same in any units: scaling a
problem and its claimed solution by any positive row, column or overall factors (a
contact problem: any change of the units of force and length) changes these numbers by
round-off only (the equilibration is covariant to 1e-12).

For an LCP built by a :class:`~lcpfric.ContactProblem` the measures above are the contact
conditions themselves in physical units (rows and columns of forces against a force scale,
of a node's displacements against its own), and ``Residuals.contact`` states them node by
node in physical terms as well (:class:`ContactResiduals`: ``P ≥ 0``, ``|S_T| ≤ μP``, gap
``D_n ≥ 0`` with ``P D_n = 0``, slip ``D_T`` against ``S_T`` at the cone's edge, the rigid
bodies' equilibrium), which names the node a violation is at. It decides nothing: its
scales are never smaller than the measures' (its force scale includes the data's), so it
cannot fail where they pass.

``natural`` (Siconos' natural-map residual ``‖min(w, z)‖₂ / max(1, ‖r‖₂)``) and the absolute
``complementarity``, ``w_min``, ``z_min``, ``equation`` are reported for comparison with other
codes; they decide nothing.

A row with no scale at all (``s_z,i = 0`` and every term zero: a component of ``M`` whose
rows all have ``r = 0``) has only exact zeros negligible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scaling import rhs_level, solution_level

__all__ = ["Residuals", "ContactResiduals", "Scales", "problem_scales", "residuals", "passes",
           "contact_residuals",
           "check", "clear_bound", "compiled_for", "use_compiled"]

_SOLUTION_BELOW_DATA = 1e-4  # how much smaller than the data's a solution's scale may be


@dataclass(frozen=True)
class Scales:
    """The problem's scales of one LCP: ``z_floor = σ d_z`` per row, ``w_floor = σ d_w``
    per column (see the module docstring)."""

    z_floor: np.ndarray
    w_floor: np.ndarray


def problem_scales(eq, r: np.ndarray, w: np.ndarray | None = None,
                   level: np.ndarray | None = None) -> Scales:
    """The problem's scales for the data ``r`` and the claimed solution ``w`` (module
    docstring); ``level`` replaces the data's level (:func:`lcpfric.scaling.rhs_level`)."""
    lvl = rhs_level(eq, r) if level is None else level
    if eq.n_comp == 1:  # the same values as below, without the per-component indexing
        size = float(lvl[0])
        if w is not None:
            lo = float(_SOLUTION_BELOW_DATA * lvl[0])
            size = min(max(float(np.maximum.reduce(np.abs(w / eq.dw))), lo), size)
        return Scales(size * eq.dz, size * eq.dw)
    if w is not None:
        lvl = np.clip(solution_level(eq, w), _SOLUTION_BELOW_DATA * lvl, lvl)
    return Scales(lvl[eq.row_comp] * eq.dz, lvl[eq.col_comp] * eq.dw)


@dataclass(frozen=True)
class ContactResiduals:
    """The contact conditions of a :class:`~lcpfric.ContactProblem` solution, per node,
    relative to the force scale ``force`` and the displacement scale of each node
    (``displacement[i]``, its own flexibility times ``force``). Arrays of length k (the
    equilibrium: m). ``worst`` names the largest violation, e.g. ``'cone at node 3'``."""

    force: float
    displacement: np.ndarray
    P_negative: np.ndarray
    cone: np.ndarray
    gap_negative: np.ndarray
    normal: np.ndarray  # P > 0 with an open gap
    slip: np.ndarray  # slip D_T not against S_T at the cone's edge
    equilibrium: np.ndarray

    @property
    def relative(self) -> float:
        return max((float(a.max(initial=0.0)) for a in self._arrays().values()), default=0.0)

    def _arrays(self) -> dict[str, np.ndarray]:
        return dict(P_negative=self.P_negative, cone=self.cone, gap_negative=self.gap_negative,
                    normal=self.normal, slip=self.slip, equilibrium=self.equilibrium)

    @property
    def worst(self) -> str:
        name, a = max(self._arrays().items(), key=lambda kv: kv[1].max(initial=0.0))
        if not a.size or a.max() <= 0:
            return ""
        where = "rigid-body row" if name == "equilibrium" else "node"
        return f"{name} at {where} {int(np.argmax(a))}"


@dataclass(frozen=True)
class Residuals:
    """What a candidate ``(w, z)`` achieves (definitions in :mod:`lcpfric.certificate`).

    The certificate: ``w_negative``, ``z_negative``, ``complementary``, ``consistent``
    (scale-invariant); ``relative`` is the largest. For a contact problem, ``contact``
    gives the same conditions node by node (it decides nothing).
    For comparison only: ``natural`` (Siconos' measure), and the absolute
    ``complementarity = max |min(w, z)|``, ``w_min``, ``z_min`` and
    ``equation = ‖z − (M w + r)‖∞``.
    """

    natural: float
    complementarity: float
    w_min: float
    z_min: float
    equation: float
    w_negative: float = 0.0
    z_negative: float = 0.0
    complementary: float = 0.0
    consistent: float = 0.0
    contact: ContactResiduals | None = None

    @property
    def relative(self) -> float:
        """The certificate's measure: ``passes(tol)`` iff ``relative ≤ tol``."""
        return max(self.w_negative, self.z_negative, self.complementary, self.consistent)

    def passes(self, tol: float) -> bool:
        """The certificate: every scale-invariant measure ≤ ``tol``."""
        return bool(self.relative <= tol)

    def as_dict(self) -> dict[str, float]:
        out = {"relative": self.relative, "w_negative": self.w_negative,
               "z_negative": self.z_negative, "complementary": self.complementary,
               "consistent": self.consistent}
        if self.contact is not None:
            out["contact"] = self.contact.relative
        out.update(natural=self.natural, complementarity=self.complementarity,
                   w_min=self.w_min, z_min=self.z_min, equation=self.equation)
        return out


def _ratio(a: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``a / scale`` with ``0 / 0 = 0`` and ``x / 0 = ±inf``."""
    if np.minimum.reduce(scale, axis=None) > 0.0:  # the common case: every scale positive
        return a / scale
    out = np.zeros(np.shape(a))
    ok = np.asarray(scale) > 0
    np.divide(a, scale, out=out, where=ok)
    zero = ~ok & (a != 0)
    out[zero] = np.copysign(np.inf, a[zero])
    return out


def _effect(absM_cols: np.ndarray, w_cols: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """``|w_j| max_i |M_ij| / Z_i`` for the given columns (rows with ``Z_i = 0`` carry no
    term of a non-zero ``w_j``, so they are left out)."""
    inv = np.zeros_like(Z)
    np.divide(1.0, Z, out=inv, where=Z > 0)
    if not absM_cols.size:
        return np.zeros(absM_cols.shape[1])
    return np.abs(w_cols) * (absM_cols * inv[:, None]).max(axis=0)


def _measures(w, z, zc, Z, scales: Scales, effect, above: float = 0.0):
    """The four measures, with row scales ``Z`` and ``effect(J)`` giving the effect measure
    of the columns ``J``; returns ``(w_negative, z_negative, complementary, consistent)``.
    The effect is computed only where the floor's measure of ``w`` exceeds ``above`` and
    matters (a negative ``w``, or a complementary pair whose ``z`` measure does too): below
    ``above`` the values are then bounds, exact above it."""
    zrel = _ratio(z, Z)
    wabs = _ratio(np.abs(w), scales.w_floor)
    neg = np.less(w, 0.0)
    J = ((wabs > above) & (neg | (zrel > above))).nonzero()[0]
    wrel = np.where(neg, -wabs, wabs)
    if J.size:
        e = effect(J)
        wrel[J] = np.sign(w[J]) * np.minimum(wabs[J], e)
    w_neg = max(0.0, -float(wrel.min()))
    z_neg = max(0.0, -float(zrel.min()))
    # a pair where one of the two is ≤ 0 has min(wrel, zrel) ≤ 0: only both-positive count
    comp = max(0.0, float(np.minimum(wrel, zrel).max()))
    cons = 0.0 if zc is z else max(0.0, float(_ratio(np.abs(z - zc), Z).max()))
    return w_neg, z_neg, comp, cons


def _clear_pass(w, z, zc, Z, w_floor, tol: float) -> bool:
    """Whether the measures of :func:`_measures` pass with no effect computed (each
    ``w_j`` measured by ``|w_j| / s_w,j`` alone): they bound the measures from above (an
    effect only lowers a measure of ``w``), so a pass here is a pass; False also when a
    scale is zero (then the full test decides)."""
    if not (np.minimum.reduce(Z) > 0.0 and np.minimum.reduce(w_floor) > 0.0):
        return False
    zrel, wrel = z / Z, w / w_floor
    worst = max(-float(np.minimum.reduce(wrel)), -float(np.minimum.reduce(zrel)),
                float(np.maximum.reduce(np.minimum(wrel, zrel))))
    if zc is not z:
        worst = max(worst, float(np.maximum.reduce(np.abs(z - zc) / Z)))
    return max(worst, 0.0) <= tol


def clear_bound(zc, r, dz, dw, row_comp, col_comp, level, w) -> float:
    """The clear-pass test of :func:`check` for ``zc = M w + r``, in loops: the largest of
    the measures :func:`_clear_pass` bounds, with the data's level per component ``level``
    (:func:`lcpfric.scaling.rhs_level`, or ``-1`` entries: computed here; ``row_comp``,
    ``col_comp`` the components' labels), or ``inf`` where that test would not decide (a
    zero scale, a value not finite). The same arithmetic as :func:`problem_scales` and
    :func:`_clear_pass`, operation for operation, so the same decision to the bit; written
    for the compiler (:func:`use_compiled`): on small problems their dozen array operations
    cost more than the product itself."""
    n = w.shape[0]
    k = level.shape[0]
    data = level.copy()
    if k and data[0] < 0.0:
        data[:] = 0.0
        for i in range(n):
            c = row_comp[i]
            data[c] = max(data[c], abs(r[i] / dz[i]))
    size = np.zeros(k)
    for j in range(n):
        if not (np.isfinite(w[j]) and np.isfinite(zc[j])):
            return np.inf
        c = col_comp[j]
        size[c] = max(size[c], abs(w[j] / dw[j]))
    for c in range(k):
        size[c] = min(max(size[c], _SOLUTION_BELOW_DATA * data[c]), data[c])
    worst = 0.0
    for i in range(n):
        wf = size[col_comp[i]] * dw[i]
        Z = max(size[row_comp[i]] * dz[i], abs(zc[i] - r[i]) + abs(r[i]))
        if not (wf > 0.0 and Z > 0.0):
            return np.inf
        wrel, zrel = w[i] / wf, zc[i] / Z
        worst = max(worst, -wrel, -zrel, min(wrel, zrel))
    return worst


_COMPILED_BOUND = [None]  # clear_bound, compiled (use_compiled)


class _Unknown(dict):
    """``n_comp`` → a read-only vector of −1 (the level to be computed by the bound)."""

    def __missing__(self, k):
        v = self[k] = np.full(k, -1.0)
        v.setflags(write=False)
        return v


_UNKNOWN = _Unknown()


def use_compiled(bound) -> None:
    """Let :func:`check` use ``bound``, :func:`clear_bound` compiled (by the Lemke backend's
    kernel loader, once numba is loaded in the process), where no ``z`` is given."""
    _COMPILED_BOUND[0] = bound


def compiled_for(z) -> bool:
    """Whether :func:`check` tries the compiled :func:`clear_bound` first."""
    return _COMPILED_BOUND[0] is not None and z is None


def residuals(M: np.ndarray, r: np.ndarray, eq, w: np.ndarray, z=None,
              contact=None) -> Residuals:
    """All the residuals of ``(w, z)`` (``z = M w + r`` when None) with the equilibration
    ``eq`` of ``M``; ``contact`` a function ``(w, z) -> ContactResiduals`` for a contact
    problem."""
    Mw = M @ w
    zc = Mw + r
    z = zc if z is None else z
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(z))):
        inf = float("inf")
        return Residuals(inf, inf, -inf, -inf, inf, inf, inf, inf, inf)
    scales = problem_scales(eq, r, w)
    absM = np.abs(M)
    Z = np.maximum(scales.z_floor, absM @ np.abs(w) + np.abs(r))
    meas = _measures(w, z, zc, Z, scales, lambda J: _effect(absM[:, J], w[J], Z))
    m = np.minimum(w, z)
    return Residuals(
        natural=float(np.linalg.norm(m) / max(1.0, np.linalg.norm(r))),
        complementarity=float(np.max(np.abs(m))),
        w_min=float(np.min(w)), z_min=float(np.min(z)),
        equation=float(np.max(np.abs(z - zc))),
        w_negative=meas[0], z_negative=meas[1], complementary=meas[2], consistent=meas[3],
        contact=None if contact is None else contact(w, z),
    )


def passes(M: np.ndarray, r: np.ndarray, eq, w: np.ndarray, z, tol: float) -> bool:
    """``residuals(...).passes(tol)``, decided with one product with ``M`` where it can be.

    The row scale is first bounded below by ``max(s_z, |(M w)_i| + |r_i|) ≤ Z_i``, which
    bounds every measure above; only where such a bound exceeds ``tol`` are the exact row
    scales (and, for ``w``, the exact effects) computed. The decision is the exact one."""
    return check(M, r, eq, w, z, tol)[0]


def check(M: np.ndarray, r: np.ndarray, eq, w: np.ndarray, z, tol: float,
          level: np.ndarray | None = None):
    """``(passes, M w + r)``: :func:`passes` and the ``z`` it computed on the way
    (``level``: :func:`lcpfric.scaling.rhs_level` of ``r``, when the caller has it)."""
    zc = M @ w + r
    if compiled_for(z) and _COMPILED_BOUND[0](
            zc, r, eq.dz, eq.dw, eq.row_comp, eq.col_comp,
            _UNKNOWN[eq.n_comp] if level is None else level, w) <= tol:
        return True, zc
    z = zc if z is None else z
    if not (np.isfinite(w).all() and np.isfinite(z).all()):
        return False, zc
    scales = problem_scales(eq, r, w, level)
    Zlo = np.maximum(scales.z_floor, np.abs(zc - r) + np.abs(r))
    if _clear_pass(w, z, zc, Zlo, scales.w_floor, tol):
        return True, zc
    bound = _measures(w, z, zc, Zlo, scales,
                      lambda J: _effect(np.abs(M[:, J]), w[J], Zlo), above=tol)
    if max(bound) > tol:
        Z = np.maximum(scales.z_floor, np.abs(M) @ np.abs(w) + np.abs(r))
        exact = _measures(w, z, zc, Z, scales, lambda J: _effect(np.abs(M[:, J]), w[J], Z),
                          above=tol)
        if max(exact) > tol:
            return False, zc
    return True, zc


def contact_residuals(layout, w, z, r) -> ContactResiduals:
    """The contact conditions of ``(w, z)`` (an increment LCP of eq. (43) with right-hand side
    ``r`` and the physical ``layout``, :class:`lcpfric.layout.Layout`), node by node in
    physical terms (module docstring).

    Scales: the force scale ``F̄`` is the largest of the forces ``|P|, |S_T|`` and of
    the data's own (the displacements ``r`` of the gaps and load terms over the largest
    flexibility; with rigid bodies also ``|HF|`` over the largest ``|A|``); the
    displacement scale of node i is its flexibility times ``F̄``, and the scale of rigid
    row j the larger of its own terms and ``F̄ max_i |A_ij|``. All change with the units
    of force and length as the quantities they judge."""
    f = layout.forces(w, z)
    mu, flex = layout.mu, layout.flexibility
    top = float(flex.max())
    r = np.asarray(r, dtype=float)
    data = float(np.abs(r[layout.displacements]).max()) / top
    HF = r[layout.q_plus]
    A_n, A_t = layout.A_n, layout.A_t
    if layout.m:
        data = max(data, float(np.abs(HF).max()) / float(np.abs(layout.A).max()))
    force = max(float(np.abs(f.P).max()), float(np.abs(f.S_T).max()), data)
    disp = flex * force
    P, S, Dn, DT = f.P, f.S_T, f.D_n, f.D_T
    normal = np.minimum(_rel(P, force), _rel(Dn, disp))
    slip = np.maximum(np.minimum(_rel(DT, disp), _rel(S + mu * P, force)),
                      np.minimum(_rel(-DT, disp), _rel(mu * P - S, force)))
    if layout.m:  # each rigid row against its own terms, and at least the force scale's
        eq = A_n.T @ P + A_t.T @ S + HF
        size = np.abs(A_n).T @ np.abs(P) + np.abs(A_t).T @ np.abs(S) + np.abs(HF)
        size = np.maximum(size, force * np.abs(layout.A).max(axis=0))
        equilibrium = _rel(np.abs(eq), size)
    else:
        equilibrium = np.zeros(0)
    return ContactResiduals(
        force=force, displacement=disp, P_negative=_rel(-P, force),
        cone=_rel(np.abs(S) - mu * P, force), gap_negative=_rel(-Dn, disp), normal=normal,
        slip=slip, equilibrium=equilibrium)




def _rel(a, scale) -> np.ndarray:
    """``max(a, 0) / scale`` with ``0 / 0 = 0`` and ``x / 0 = inf``."""
    out = np.zeros(np.shape(a))
    pos, ok = a > 0, np.asarray(scale) > 0
    np.divide(a, scale, out=out, where=pos & ok)
    out[pos & ~ok] = np.inf
    return out
