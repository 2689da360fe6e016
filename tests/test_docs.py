"""The documentation builds with no warning: the README's docs command (``-W``: every warning
is an error) into a temporary directory, in a fresh interpreter."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # about 15 s
def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx", reason="sphinx is not installed (pip install -e '.[docs]')")
    # the build judges the docs, not how this shell asks Python to show its warnings
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         str(ROOT / "docs"), str(tmp_path / "html")],
        cwd=ROOT, env=env, capture_output=True, text=True,
    )
    assert out.returncode == 0, f"the docs build failed:\n{out.stderr}"
    assert not out.stderr.strip(), f"the docs build warned:\n{out.stderr}"
    assert (tmp_path / "html" / "api" / "lcpfric.html").is_file()
