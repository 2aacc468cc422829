"""The bundled sample house, found both in an installed package and in a source checkout."""

from __future__ import annotations

from pathlib import Path

SAMPLE_HOUSE = "house.glb"


def sample_house_path() -> Path:
    """Path of the bundled ``house.glb``.

    Installed, ``assets/`` is the package ``archwalk.assets`` (see pyproject's package-dir);
    in a checkout that was never installed it is the ``assets/`` folder next to ``archwalk/``."""
    import importlib.resources

    try:
        resource = importlib.resources.files("archwalk.assets") / SAMPLE_HOUSE
        if resource.is_file():
            return Path(str(resource))
    except (ModuleNotFoundError, TypeError):  # not installed as a package: use the checkout
        pass
    return Path(__file__).resolve().parents[2] / "assets" / SAMPLE_HOUSE
