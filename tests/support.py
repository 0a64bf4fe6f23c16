"""Helpers shared by the test modules (imported as ``support``; tests/ is on sys.path)."""

from __future__ import annotations

import os
from pathlib import Path

from click.testing import CliRunner, Result

from lmopt.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
"""The checkout: configs/, networks/ and lmopt/ below it."""


def cli_runner() -> CliRunner:
    """A runner that keeps stderr apart from stdout (click >= 8.2 always does)."""
    try:
        return CliRunner(mix_stderr=False)  # click < 8.2
    except TypeError:
        return CliRunner()


def invoke(*args: object) -> Result:
    """Run ``lmopt ARGS...`` in-process, stdout and stderr apart."""
    return cli_runner().invoke(main, [str(a) for a in args])


def restamp(path: str | os.PathLike[str]) -> None:
    """Write a file's checksum header again after an in-place edit, as if lmopt had written
    the edited file: for tests of what readers do with such contents, not of damage
    (tests/io/test_integrity.py)."""
    from lmopt.io.integrity import HDF5_SIGNATURE, HEADER_SIZE, file_header

    with open(path, "rb") as f:
        data = f.read()
    if data[:8] == HDF5_SIGNATURE:
        return  # no header: an older lmopt's file
    body = data[HEADER_SIZE:]
    with open(path, "wb") as f:
        f.write(file_header(body) + body)


def fake_check(
    label: str,
    values: dict[str, float],
    *,
    network: str | None = None,
    comfort: float = 0.1,
    ratio: float = 1.01,
    v_lin: float = 80.0,
    v_nl: float = 60.0,
):
    """A :class:`~lmopt.optimisation.nonlinear_check.DesignCheck` with made-up numbers, for
    tests of what stores and reads ``/nonlinear`` (not of the check itself)."""
    import numpy as np

    from lmopt.optimisation.nonlinear_check import DesignCheck
    from lmopt.railway.nonlinear_critical_speed import NonlinearCriticalSpeed

    crit = NonlinearCriticalSpeed(
        v_nl,
        speeds=[v_nl + 4.0, v_nl + 2.0, v_nl, v_nl - 2.0],
        amplitudes=[6e-3, 5e-3, 4e-3, 1e-4],
        sustained=[True, True, True, False],
        flange_contact=[False] * 4,
        step_m_s=2.0,
        note="made up",
    )
    t = np.linspace(0.0, 12.0, 1201)
    y = 1e-3 * np.sin(t) * np.exp(-t / 4)
    return DesignCheck(
        label=label,
        network=network or label,
        values=dict(values),
        points=["V30"],
        speeds_m_s=[30.0],
        frequency_comfort=[comfort],
        linear_comfort_per_point=[comfort],
        nonlinear_comfort_per_point=[comfort * ratio],
        linear_comfort=comfort,
        nonlinear_comfort=comfort * ratio,
        frequency_domain_comfort=comfort,
        comfort_unit="m/s^2",
        max_utilisation=[0.4],
        max_lateral_displacement_m=[2e-3],
        flange_contact=[False],
        linear_critical_speed_m_s=v_lin,
        critical=crit,
        step_forces_n=[1e4, 1e5],
        step_speed_m_s=40.0,
        step_time_s=t,
        step_linear=[y, 10 * y],
        step_nonlinear=[y, 8 * y],
    )
