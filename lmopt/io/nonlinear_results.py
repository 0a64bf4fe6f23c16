"""The nonlinear check in the results file: ``/nonlinear``, written by ``lmopt nonlinear``.

An addition to the layout of :mod:`lmopt.io.results` (``format_version`` 1 readers ignore
the group). A new check replaces the whole group.

``/nonlinear``
    attributes ``creep_law``, ``friction_coefficient``, ``time_step_s`` (s),
    ``track_length_m`` (m), ``seed``, ``flange_clearance_m`` (m), ``config_sha256`` (of
    the configuration the check ran on), ``ranking`` (JSON: ``linear_order``, ``nonlinear_order``,
    ``rank_correlation``, ``order_changes``, ``best_linear``, ``best_nonlinear``),
    ``complete`` (written last).

``/nonlinear/designs/<label>`` (``baseline`` or a network name; in the order checked)
    attributes ``record`` (JSON: the record ``lmopt nonlinear --json`` prints, units in
    the key names; comfort in ``comfort_unit``), ``network``,
    ``linear_critical_speed_m_s``, ``nonlinear_critical_speed_m_s``, ``linear_comfort``,
    ``nonlinear_comfort``, ``comfort_unit``.

    datasets (each with a ``units`` attribute)

    ===========================  =================================================
    ``bifurcation/speed_m_s``    speeds of the continuation, m/s, descending
    ``bifurcation/amplitude_m``  limit-cycle amplitude there (half peak-to-peak of the
                                 leading wheelset's displacement relative to the rail), m
    ``bifurcation/sustained``    bool, whether the cycle was sustained
    ``step/time_s``              times of the step test, s
    ``step/forces_n``            the step forces, N
    ``step/linear``              carbody lateral displacement, linear model, m,
                                 ``(n_forces, n_t)``
    ``step/nonlinear``           the same with the nonlinear contact (NaN after a
                                 divergence)
    ===========================  =================================================

Writing copies the file into memory, writes the group and renames the copy over the
original (:func:`lmopt.io.safe_files.written_from_memory`): an interruption leaves the
file as it was.

Checksums: the file's CRC-32 (its header) covers every byte, ``/nonlinear`` included, and
the group carries a manifest of checksums over its tree (attribute ``checksums``,
:mod:`lmopt.io.integrity`): :func:`lmopt.io.results.read_results` verifies the file and,
when it fails, names ``/nonlinear`` and the dataset or attribute damaged;
:func:`read_nonlinear` verifies the group itself (so a salvaging read never takes a
damaged check).
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from lmopt.formatting import json_safe
from lmopt.io import integrity
from lmopt.io.results_format import open_results, to_str
from lmopt.io.safe_files import written_from_memory

__all__ = ["read_nonlinear", "write_nonlinear"]

log = logging.getLogger("lmopt")


def _put(g: Any, name: str, data: Any, units: str) -> None:
    ds = g.create_dataset(name, data=data)
    ds.attrs["units"] = units


def write_nonlinear(
    path: str | os.PathLike[str],
    checks: Sequence[Any],
    ranking: dict[str, Any],
    settings: dict[str, Any],
) -> None:
    """Replace ``/nonlinear`` of an existing results file with these checks, crash safe.

    ``checks`` are :class:`lmopt.optimisation.nonlinear_check.DesignCheck`; ``settings``
    holds the root attributes (``creep_law``, ``friction_coefficient``, ``time_step_s``,
    ``track_length_m``, ``seed``, ``config_sha256``).
    """
    path = os.fspath(path)
    with open_results(path):
        pass
    with written_from_memory(path, source=path) as f:
        if "nonlinear" in f:
            del f["nonlinear"]
        top = f.create_group("nonlinear", track_order=True)
        for k, v in settings.items():
            top.attrs[k] = "" if v is None else v
        designs = top.create_group("designs", track_order=True)
        for c in checks:
            g = designs.create_group(c.label)
            rec = c.record()
            g.attrs["record"] = json.dumps(json_safe(rec))
            for k in (
                "network",
                "linear_critical_speed_m_s",
                "nonlinear_critical_speed_m_s",
                "linear_comfort",
                "nonlinear_comfort",
                "comfort_unit",
            ):
                g.attrs[k] = rec[k]
            b = g.create_group("bifurcation")
            _put(b, "speed_m_s", np.asarray(c.critical.speeds, float), "m/s")
            _put(b, "amplitude_m", np.asarray(c.critical.amplitudes, float), "m")
            _put(b, "sustained", np.asarray(c.critical.sustained, bool), "1")
            s = g.create_group("step")
            t = np.zeros(0) if c.step_time_s is None else np.asarray(c.step_time_s, float)
            _put(s, "time_s", t, "s")
            _put(s, "forces_n", np.asarray(c.step_forces_n, float), "N")
            shape = (len(c.step_forces_n), t.size)
            _put(s, "linear", np.asarray(c.step_linear, float).reshape(shape), "m")
            _put(s, "nonlinear", np.asarray(c.step_nonlinear, float).reshape(shape), "m")
        top.attrs["ranking"] = json.dumps(json_safe(ranking))
        top.attrs["complete"] = True
        integrity.stamp(top)


def read_nonlinear(path: str | os.PathLike[str], *, arrays: bool = True) -> dict[str, Any] | None:
    """``/nonlinear`` of a results file: ``{"settings", "ranking", "designs"}``, each design
    its record plus (``arrays``) the arrays (``bifurcation``, ``step``) under ``"arrays"``.

    Returns ``None`` when the group is absent or incomplete, or when it fails its checksums
    (logged as a warning: a strict :func:`lmopt.io.results.read_results` names the damage).
    """
    with open_results(os.fspath(path)) as f:
        top = f.get("nonlinear")
        if top is None or not top.attrs.get("complete", False):
            return None
        problems = integrity.verify(top)
        if problems:
            log.warning("%s: /nonlinear is damaged (%s); not read", path, "; ".join(problems[:3]))
            return None
        settings = {
            k: (to_str(v) if isinstance(v, bytes | str | np.bytes_) else v.item())
            for k, v in top.attrs.items()
            if k not in ("ranking", "complete")
        }
        out: dict[str, Any] = {
            "settings": settings,
            "ranking": json.loads(to_str(top.attrs["ranking"])),
            "designs": {},
        }
        for name, g in top["designs"].items():
            rec = json.loads(to_str(g.attrs["record"]))
            if not arrays:
                out["designs"][name] = rec
                continue
            rec["arrays"] = {
                f"{grp}/{k}": np.asarray(g[grp][k][()])
                for grp in ("bifurcation", "step")
                for k in g[grp]
            }
            out["designs"][name] = rec
        return out
