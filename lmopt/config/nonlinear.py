"""The ``nonlinear:`` section: the wheel-rail contact data and the check's settings.

Matrix entries are variable NAMES, read from the model file of each operating point
and stability export (the rows depend on the speed, as the creepage outputs do)::

    nonlinear:
      creepage: {displacement: creep_Gx, velocity: creep_Gv, input: creep_Gu}
      creep_coefficients: creep_D     # N per row, both wheels (the export's Kalker values)
      force_map: contact_W            # n x rows: generalised force of a unit row force
      wheel_loads: {static: wheel_load_static, displacement: wheel_load_Gx,
                    velocity: wheel_load_Gv}
      flange: {displacement: flange_Gx, input: flange_Gu, force_map: flange_W,
               clearance_m: 0.0075, stiffness_n_m: 1.0e7}
      friction_coefficient: 0.3
      creep_law: polach               # or shen_hedrick_elkins, linear
      kalker_load_exponent: 0.6667    # f ~ (Q/Q0)^n; 0 keeps them constant
      rolling_radius_difference: {file: rrd.csv, conicity: 0.15, r0_m: 0.46}  # optional
      time_step_s: 0.001
      comfort: {track_length_m: 2000, seed: 1}
      critical_speed: {start_m_s: 90, stop_m_s: 20, step_m_s: 2, disturbance_m: 0.006,
                       settle_s: 10, step_s: 5, window_s: 1, amplitude_tol_m: 2.0e-4}
      step_test: {forces_n: [1.0e4, 1.0e5], wheelset: 1, output: carbody_y,
                  speed_m_s: 40, duration_s: 12}

The rolling-radius table is a text file of two columns, the lateral displacement of the
wheelset relative to the track ``d`` (m, increasing) and ``r_left - r_right`` (m).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lmopt.config.context import Context
from lmopt.railway.creep import CREEP_LAWS

__all__ = ["NonlinearConfig", "parse_nonlinear"]


@dataclass(frozen=True)
class NonlinearConfig:
    """The validated ``nonlinear:`` section (units in the key names; see the module)."""

    creepage: dict[str, str]
    creep_coefficients: str
    force_map: str
    wheel_loads: dict[str, str]
    flange: dict[str, str]
    clearance_m: float
    flange_stiffness_n_m: float
    friction_coefficient: float
    creep_law: str
    kalker_load_exponent: float
    rolling_radius: tuple[np.ndarray, np.ndarray, float, float] | None
    time_step_s: float
    track_length_m: float
    seed: int | None
    critical_speed: dict[str, float | None] = field(default_factory=dict)
    step_forces_n: tuple[float, ...] = (1.0e4, 1.0e5)
    step_wheelset: int = 1
    step_output: str | None = None
    step_speed_m_s: float | None = None
    step_duration_s: float = 12.0


_CS_KEYS = {
    "start_m_s": None,
    "stop_m_s": 20.0,
    "step_m_s": 2.0,
    "disturbance_m": 0.006,
    "settle_s": 10.0,
    "step_s": 5.0,
    "window_s": 1.0,
    "amplitude_tol_m": 2.0e-4,
}


def _rows(ctx: Context, value: Any, key: str, allowed: set[str], required: set[str]):
    m = ctx.mapping(value, key, allowed, required)
    return {k: ctx.string(v, f"{key}.{k}") for k, v in m.items()}


def _table(ctx: Context, path: Path, key: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        data = np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ctx.fail(key, f"cannot read the rolling-radius table {path}: {exc}") from None
    if data.shape[1] != 2 or data.shape[0] < 2:
        raise ctx.fail(key, "expected two columns: d (m) and r_left - r_right (m), 2+ rows")
    if not np.all(np.isfinite(data)) or np.any(np.diff(data[:, 0]) <= 0):
        raise ctx.fail(key, "the lateral displacements must be finite and increasing")
    return data[:, 0].copy(), data[:, 1].copy()


def parse_nonlinear(ctx: Context, value: Any) -> NonlinearConfig:
    """Validate the ``nonlinear:`` mapping; errors name the file and the key."""
    top = ctx.mapping(
        value,
        "nonlinear",
        {
            "creepage", "creep_coefficients", "force_map", "wheel_loads", "flange",
            "friction_coefficient", "creep_law", "kalker_load_exponent",
            "rolling_radius_difference", "time_step_s", "comfort", "critical_speed",
            "step_test",
        },
        required={"creepage", "creep_coefficients", "force_map", "wheel_loads", "flange",
                  "friction_coefficient"},
    )
    creepage = _rows(ctx, top["creepage"], "nonlinear.creepage",
                     {"displacement", "velocity", "input"}, {"displacement", "velocity"})
    loads = _rows(ctx, top["wheel_loads"], "nonlinear.wheel_loads",
                  {"static", "displacement", "velocity"}, {"static"})
    fm = ctx.mapping(top["flange"], "nonlinear.flange",
                     {"displacement", "input", "force_map", "clearance_m", "stiffness_n_m"},
                     {"displacement", "force_map", "clearance_m", "stiffness_n_m"})
    flange = {k: ctx.string(fm[k], f"nonlinear.flange.{k}")
              for k in ("displacement", "input", "force_map") if k in fm}
    rr = None
    if top.get("rolling_radius_difference") is not None:
        key = "nonlinear.rolling_radius_difference"
        rm = ctx.mapping(top["rolling_radius_difference"], key, {"file", "conicity", "r0_m"},
                         {"file", "conicity", "r0_m"})
        d, dr = _table(ctx, ctx.path(rm["file"], f"{key}.file"), f"{key}.file")
        rr = (d, dr, ctx.number(rm["conicity"], f"{key}.conicity", minimum=0.0),
              ctx.number(rm["r0_m"], f"{key}.r0_m", positive=True))
    cm = ctx.mapping(top.get("comfort"), "nonlinear.comfort", {"track_length_m", "seed"})
    cs_raw = ctx.mapping(top.get("critical_speed"), "nonlinear.critical_speed", set(_CS_KEYS))
    cs: dict[str, float | None] = {}
    for k, default in _CS_KEYS.items():
        v = cs_raw.get(k, default)
        cs[k] = None if v is None else ctx.number(v, f"nonlinear.critical_speed.{k}",
                                                   positive=True)
    if cs["start_m_s"] is not None and cs["start_m_s"] <= cs["stop_m_s"]:
        raise ctx.fail("nonlinear.critical_speed.start_m_s",
                       "the starting speed must be above stop_m_s")
    st = ctx.mapping(top.get("step_test"), "nonlinear.step_test",
                     {"forces_n", "wheelset", "output", "speed_m_s", "duration_s"})
    forces = st.get("forces_n", [1.0e4, 1.0e5])
    if not isinstance(forces, list) or not forces:
        raise ctx.fail("nonlinear.step_test.forces_n", "expected a list of forces (N)")
    seed = cm.get("seed")
    return NonlinearConfig(
        creepage=creepage,
        creep_coefficients=ctx.string(top["creep_coefficients"], "nonlinear.creep_coefficients"),
        force_map=ctx.string(top["force_map"], "nonlinear.force_map"),
        wheel_loads=loads,
        flange=flange,
        clearance_m=ctx.number(fm["clearance_m"], "nonlinear.flange.clearance_m", minimum=0.0),
        flange_stiffness_n_m=ctx.number(fm["stiffness_n_m"], "nonlinear.flange.stiffness_n_m",
                                        minimum=0.0),
        friction_coefficient=ctx.number(top["friction_coefficient"],
                                        "nonlinear.friction_coefficient", positive=True,
                                        maximum=2.0),
        creep_law=ctx.string(top.get("creep_law", "polach"), "nonlinear.creep_law", CREEP_LAWS),
        kalker_load_exponent=ctx.number(top.get("kalker_load_exponent", 2.0 / 3.0),
                                        "nonlinear.kalker_load_exponent", minimum=0.0,
                                        maximum=2.0),
        rolling_radius=rr,
        time_step_s=ctx.number(top.get("time_step_s", 1e-3), "nonlinear.time_step_s",
                               positive=True, maximum=0.05),
        track_length_m=ctx.number(cm.get("track_length_m", 2000.0),
                                  "nonlinear.comfort.track_length_m", positive=True,
                                  maximum=1e6),
        seed=None if seed is None else ctx.integer(seed, "nonlinear.comfort.seed"),
        critical_speed=cs,
        step_forces_n=tuple(ctx.number(f, f"nonlinear.step_test.forces_n[{i}]", positive=True)
                            for i, f in enumerate(forces)),
        step_wheelset=ctx.integer(st.get("wheelset", 1), "nonlinear.step_test.wheelset",
                                  minimum=1),
        step_output=None if st.get("output") is None
        else ctx.string(st["output"], "nonlinear.step_test.output"),
        step_speed_m_s=None if st.get("speed_m_s") is None
        else ctx.number(st["speed_m_s"], "nonlinear.step_test.speed_m_s", positive=True),
        step_duration_s=ctx.number(st.get("duration_s", 12.0), "nonlinear.step_test.duration_s",
                                   positive=True, maximum=600.0),
    )
