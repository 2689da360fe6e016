"""Sphinx configuration of lcpfric's documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (warnings are errors).
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# document this checkout's package, and load the local extension
sys.path[:0] = [str(HERE.parent), str(HERE / "_ext")]

import lcpfric  # noqa: E402

project = "lcpfric"
author = "lcpfric authors"
copyright = "lcpfric authors"
release = version = lcpfric.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "myst_parser",
    "lcpfric_api",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
templates_path = []

# the API pages, one per module (docs/api/<module>.rst); lcpfric_api gives each name of a
# module's __all__ one home among them
api_modules = sorted(p.stem for p in (HERE / "api").glob("lcpfric*.rst"))

autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autosummary_generate = False
# methods are described by autodoc (:members:), not listed again by numpydoc
numpydoc_show_class_members = False

html_theme = "alabaster"
html_title = f"lcpfric {release}"
