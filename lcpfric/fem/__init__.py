"""The finite-element layer: scikit-fem bodies condensed onto their contact nodes.

A pipeline that reads top to bottom (mesh → body → condensation → contact → problem)::

    >>> import numpy as np
    >>> from lcpfric import fem
    >>> x = np.linspace(-1.0, 1.0, 9)
    >>> lower = fem.Body("lower", fem.block(x, np.linspace(-1.0, 0.0, 5)), E=1.0, nu=0.3,
    ...                  supports=[fem.Support("bottom", "xy")])
    >>> upper = fem.Body("upper", fem.block(x, np.linspace(0.0, 1.0, 5)), E=1.0, nu=0.3,
    ...                  supports=[fem.Support("top", "x")], rigid=["y", "rz"],
    ...                  rigid_center=(0.0, 1.0))   # free to sink and to tilt about (0, 1)
    >>> model = fem.ContactModel([upper, lower], [fem.ContactPair("upper", "bottom",
    ...                                                             "lower", "top")])
    >>> built = model.build(preload=[fem.Pressure("upper", "top", 0.1)])
    >>> prob = built.problem   # model.problem(...) when the fields are not wanted
    >>> prob.k, prob.m, bool(np.allclose(prob.B_nt, prob.B_tn.T))
    (9, 2, True)
    >>> round(float(prob.HF[0]), 12)   # −(work of the pressure 0.1 × width 2 per unit q_y)
    0.2
    >>> import lcpfric
    >>> state = prob.advance(None, lcpfric.solve(prob.lcp(), backend="lemke"), 0.0)
    >>> fields = built.recover(state)   # displacements, stresses, contact tractions
    >>> round(float(fields.regions[0].P.sum()), 12)   # the whole load passes the contact
    0.2

Modules: :mod:`~lcpfric.fem.elasticity` (the material laws :class:`PlaneStrain` and
:class:`Axisymmetric`), :mod:`~lcpfric.fem.meshes`,
:mod:`~lcpfric.fem.body`, :mod:`~lcpfric.fem.condense` (eq. (16)–(18)),
:mod:`~lcpfric.fem.contact` (pairing and the sign conventions, eq. (19), (25), (28), (35)),
:mod:`~lcpfric.fem.model` (several bodies and regions → ``ContactProblem``),
:mod:`~lcpfric.fem.fields` (recovery and VTU export).
"""

from ..optional import check

check("skfem", "fem", "lcpfric.fem (the finite-element layer)")

from .body import Body, NodalForce, Pressure, RigidForce, Support, Traction  # noqa: E402
from .condense import Condensed, condense  # noqa: E402
from .contact import ContactPair, PairGeometry, pair_nodes  # noqa: E402
from .elasticity import LAWS, Axisymmetric, Law, PlaneStrain  # noqa: E402
from .fields import RECOVERIES, BodyField, Fields, RegionTraction, export_vtu, recover, tractions  # noqa: E402  # noqa: E402
from .meshes import block, columns, graded, refined_line, split  # noqa: E402
from .model import Built, ContactModel, Loading, LoadPattern, PatternTerms  # noqa: E402

__all__ = [
    "Body",
    "Support",
    "Pressure",
    "Traction",
    "NodalForce",
    "RigidForce",
    "Condensed",
    "condense",
    "ContactPair",
    "PairGeometry",
    "pair_nodes",
    "ContactModel",
    "LoadPattern",
    "Loading",
    "PatternTerms",
    "Built",
    "Law",
    "PlaneStrain",
    "Axisymmetric",
    "LAWS",
    "block",
    "columns",
    "graded",
    "split",
    "tractions",
    "RECOVERIES",
    "refined_line",
    "recover",
    "export_vtu",
    "Fields",
    "BodyField",
    "RegionTraction",
]
