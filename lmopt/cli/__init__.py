"""The ``lmopt`` command line (one module per command; the group in :mod:`lmopt.cli.main`)."""

from lmopt.cli.main import main

__all__ = ["main"]
