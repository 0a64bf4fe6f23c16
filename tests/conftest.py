"""Shared fixtures. ``tests/`` is on sys.path, so ``support`` and ``twomass`` import directly."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from click.testing import Result
from support import ROOT, invoke


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The checkout's root folder."""
    return ROOT


@pytest.fixture
def lmopt_cli() -> Callable[..., Result]:
    """``lmopt_cli("check", cfg)`` runs the command in-process."""
    return invoke


@pytest.fixture
def shipped_configs(tmp_path: Path) -> Path:
    """A private copy of ``configs/`` (configs and exported matrices) to run and modify."""
    dst = tmp_path / "configs"
    shutil.copytree(ROOT / "configs", dst)
    return dst
