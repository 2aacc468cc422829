"""pyproject.toml lists its packages by name: every folder of the archwalk package that holds
Python modules must be among them, or `pip install .` (not editable) leaves it out and the
installed program fails to import it."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def test_every_python_package_folder_is_listed_in_pyproject():
    tomllib = pytest.importorskip("tomllib")
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(config["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts)
             for p in (REPO / "archwalk").rglob("__init__.py")}
    missing = sorted(found - listed)
    assert not missing, f"package folders missing from pyproject.toml's packages: {missing}"
