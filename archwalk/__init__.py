"""archwalk: a first-person walkthrough viewer for architectural models."""

__version__ = "0.1.0"
