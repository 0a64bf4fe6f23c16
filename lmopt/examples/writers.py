"""Ready-to-run examples a new user can write out: ``lmopt example NAME DIR``.

``vehicle``
    The reference four-axle vehicle (:mod:`lmopt.railway.vehicle`, Manchester
    Benchmark Vehicle 1 parameters) in three questions. ``vehicle.yaml`` is the
    co-design (:mod:`lmopt.examples.codesign`): exports at 30 to 70 m/s without
    either lateral suspension, two device groups, the primary lateral ``k_y || c``
    per wheelset with free values and the secondary lateral per bogie searched over
    L1..L6, with each design's comfort-against-wear front.
    ``vehicle_secondary.yaml`` (:mod:`lmopt.examples.secondary`): exports without the
    secondary lateral springs and dampers, L1..L6 and every network of up to four
    elements at the secondary. ``vehicle_primary.yaml``: exports at 20, 30 and 40 m/s
    (and at 60 m/s for stability only) with the primary lateral suspension removed,
    L1..L6 in the primary lateral position with k_y free, ERRI B176 low track, ride
    comfort (Wd-weighted RMS carbody lateral acceleration over the leading bogie, the
    worst of the three speeds) against wear (T-gamma of the leading wheelset on random
    track) as a Pareto sweep of every network, an RMS primary-deflection constraint and
    stability up to 44 m/s (1.1 x the top speed).
``two_mass``
    The paper's two-mass system and ``two_mass.yaml``.

The shipped ``configs/`` folder holds exactly what these write.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from lmopt.examples.codesign import write_vehicle_codesign
from lmopt.examples.nonlinear_section import nonlinear_section
from lmopt.examples.secondary import write_vehicle_secondary
from lmopt.examples.vehicle_exports import export_filename, write_exports
from lmopt.railway.vehicle import VehicleParameters

VEHICLE_SPEEDS = (20.0, 30.0, 40.0)
STABILITY_SPEEDS = (60.0,)
"""Exports used only for stability and the critical speed (``stability.exports``)."""

_VEHICLE_YAML = """\
# Primary lateral suspension of a four-axle passenger vehicle (lmopt reference
# vehicle: Manchester Benchmark Vehicle 1 parameters, 17 lateral DOFs, linear
# creep forces with conicity {conicity}, f11 = f22 = {f11:.3g} N). Written by
# `lmopt example vehicle`. The exports hold the base vehicle WITHOUT the primary
# lateral springs; V places one device per wheelset (both sides lumped, lever
# arms to bogie yaw and roll included). lmopt sees only these numbers.
name: vehicle_primary

model:
  file: vehicle/{first}
  M: M0                     # kg, kg m^2
  C: C0                     # Ns/m (creep damping falls as 1/V: one export per speed)
  K: K0                     # N/m (non-symmetric: creep forces)
  B: B                      # inputs: track alignment at wheelsets 1..4 (m)
  dof_names: dof_names
  input_names: input_names

operating_points:           # exports at three speeds; the cost is the worst of them
{points}
aggregate: max

location:
  V: V
  device_names: [primary1, primary2, primary3, primary4]

track:
  inputs: [track_y1, track_y2, track_y3, track_y4]
  positions_m: [0.0, {p2:.4g}, {p3:.4g}, {p4:.4g}]   # behind the leading wheelset: 0, 2b, 2l, 2l+2b
  spectrum: {{type: erri_b176, level: low}}

networks: [L1, L2, L3, L4, L5, L6]

outputs:
  # carbody floor (1.0 m above rail, 0.8 m below the carbody CoG) over the leading bogie
  - name: floor_front
    kind: acceleration
    dofs: {{carbody_y: 1.0, carbody_yaw: {l:.4g}, carbody_roll: 0.8}}
  - {{name: floor_centre, kind: acceleration, dofs: {{carbody_y: 1.0, carbody_roll: 0.8}}}}
  - {{name: deflection1, kind: device_deflection, device: primary1}}
  # wheel-rail creepages of the leading wheelset: rows exported with each speed's matrices
  - {{name: gamma_x1, kind: combination, rows: {{displacement: creep_Gx, velocity: creep_Gv,
      input: creep_Gu}}, row: gamma_x1, row_names: creep_names}}
  - {{name: gamma_y1, kind: combination, rows: {{displacement: creep_Gx, velocity: creep_Gv,
      input: creep_Gu}}, row: gamma_y1, row_names: creep_names}}

# The conventional primary lateral: the benchmark's stiffness (2 x 3.884e6 N/m per
# wheelset) with a small bush damping (an assumption; the benchmark gives none).
# Its critical speed is about 85 m/s (87 m/s without the bush damping).
baseline:
  network: L1
  values: {{k_y: {kpy:.6g}, c_s: 1.0e4}}

# Stable by a margin at every operating speed, and stable (the critical speed) up to
# 1.1 x the top operating speed. A softer primary lateral spring lowers the critical
# speed steeply: about 50 m/s at k_y = 2e6 N/m. The export at {vstab:g} m/s carries no
# cost: it is used for stability and, with the others, for the speed-parametric model
# (C(V) = C_a + C_b/V) on which every critical speed is computed.
stability:
  min_decay_rate: 0.05      # 1/s, at every operating speed
  critical_speed_min: {vmin:.4g}  # m/s = 1.1 x {vtop:g} m/s
  exports:
{stab_points}

optimisation:
  seed: 2026
  pareto_points: 5          # every network's front between the two cost terms
  bounds:                   # k_y is free: the static (curving) stiffness of the primary
    k_y: [1.0e6, 2.0e7]
    c_s: [1.0e2, 1.0e6]
    k_s: [1.0e5, 1.0e8]
    b_s: [1.0, 2.0e4]
    b_s2: [1.0, 2.0e4]
  cost:
    # ride comfort: Wd-weighted RMS lateral floor acceleration over the leading bogie
    - {{type: track_rms, outputs: [floor_front], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, weight: 1.0}}
    # wear: T-gamma of the leading wheelset on random track (N), 2 f11 gamma_x^2 +
    # 2 f22 gamma_y^2 averaged under the track; weight 0 here, swept by pareto_points
    - {{type: track_wear, outputs: [gamma_x1, gamma_y1], coefficients: [{w11:.6g}, {w22:.6g}],
        f_min_hz: 0.1, f_max_hz: 20.0, n_frequencies: 400, weight: 0.0}}
  constraints:
    - {{type: track_rms, outputs: [deflection1], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: 3.5e-4}}   # m RMS, leading wheelset
  report:                   # evaluated for the baseline and each optimum, not optimised
    # T-gamma on random track at each optimum (the weight-0 cost term above)
    - {{type: track_wear, outputs: [gamma_x1, gamma_y1], coefficients: [{w11:.6g}, {w22:.6g}],
        f_min_hz: 0.1, f_max_hz: 20.0, n_frequencies: 400}}
    - {{type: track_rms, outputs: [floor_centre], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400}}
  global: {{algorithm: GN_DIRECT_L, max_evaluations: 60, max_time_s: 60}}
  # COBYLA takes the deflection limit and the critical speed as constraints itself
  local: {{algorithm: LN_COBYLA, max_evaluations: 80, max_time_s: 60, xtol_rel: 1.0e-4}}

# Steady curving (static solve with each network's static stiffness): leading wheelset
curving:
  radius_m: 1000.0
  unbalanced_acceleration: 0.5    # m/s^2 (cant deficiency)
  forces: curve_F
  outputs:
    - {{name: aoa1, rows: {{displacement: aoa_G}}, row: 1, curve_terms: aoa_r, unit: rad}}
    - {{name: gamma_x1, rows: {{displacement: creep_Gx}}, row: 1, curve_terms: curve_Gr}}
    - {{name: gamma_y1, rows: {{displacement: creep_Gx}}, row: 2, curve_terms: curve_Gr}}
  tgamma: {{outputs: [gamma_x1, gamma_y1], coefficients: [{w11:.6g}, {w22:.6g}]}}

"""


_VEHICLE_NONLINEAR_INTRO = """\
# The nonlinear wheel-rail check of the best designs (`lmopt nonlinear results/vehicle_primary.h5`):
# the exports' linear creep forces replaced by saturating ones. Rows and maps are in
# every export (lmopt.railway.vehicle_contact): creepages as above; creep_D = the
# Kalker values the export used (2 f11, 2 f22 per wheelset, N); contact_W = V Gv' (the
"""
"""The opening comment of vehicle_primary.yaml's ``nonlinear:`` section (its creepage rows are
defined above it, under ``curving``)."""


_TWO_MASS_YAML = """\
# The two-mass system of Lewis et al. (ISMA 2018), section 3, with Table 1 values.
#
# Reading of Figure 1 (the figure is missing from the text; this reading is
# consistent with it): spring k1 from mass 1 to ground; spring k2 and damper c1
# between the masses; spring k3 from mass 2 to ground; the device Y(s) between
# the masses (V = [1, -1]^T, so Lm = [[1, -1], [-1, 1]], paper eq. 33).
# Forces Fs1 on mass 1 and Fs2 on mass 2 are the inputs.
# m1 = 1250 kg, m2 = 3000 kg, k1 = 8e5, k2 = 9e5, k3 = 6.8e5 N/m, c1 = 6.3e4 Ns/m.
name: two_mass

model:
  file: two_mass/model.npz      # relative paths resolve from this file's folder
  M: M0                         # kg
  C: C0                         # Ns/m
  K: K0                         # N/m
  B: B                          # inputs: forces (N) on mass 1 and mass 2
  dof_names: dof_names          # mass1, mass2 (lateral displacement, m)
  input_names: input_names      # Fs1, Fs2

location:
  V: V                          # one device between the masses

networks: [L1, L2, L3, L4, L5, L6]   # from networks/ (a reconstruction of the paper's Figure 2)

outputs:
  - {name: x1, kind: displacement, dofs: {mass1: 1.0}}
  - {name: a1, kind: acceleration, dofs: {mass1: 1.0}}
  - {name: deflection, kind: device_deflection, device: 1}
  - {name: force, kind: device_force, device: 1}

baseline: {network: L1}         # L1 at its Table 1 defaults

stability:
  min_decay_rate: 0.0           # 1/s: every pole must have Re(p) <= -min_decay_rate

optimisation:
  seed: 1
  fixed: [k_y]                  # keep the bush's static stiffness at its default
  cost:
    # RMS displacement of mass 1 (m) under white-noise forces on both masses:
    # H2 norm, intensities in N^2 s (two-sided, E[F(t)F(t')] = W delta(t - t')).
    type: h2
    outputs: [x1]
    inputs: {Fs1: 1.0, Fs2: 1.0}
  global: {algorithm: GN_DIRECT_L, max_evaluations: 600, max_time_s: 20}
  local:  {algorithm: LN_BOBYQA, max_evaluations: 400, max_time_s: 10}
"""


def write_vehicle(directory: str | Path, *, overwrite: bool = False) -> Path:
    """Write the reference vehicle's three examples into ``directory``: the co-design
    ``vehicle.yaml`` (:mod:`lmopt.examples.codesign`), ``vehicle_secondary.yaml``
    (:mod:`lmopt.examples.secondary`) and ``vehicle_primary.yaml``
    (:func:`write_vehicle_primary`), with their exports under ``directory/vehicle/``.

    Returns
    -------
    pathlib.Path
        The co-design config, ``vehicle.yaml``.
    """
    directory = Path(directory)
    for name in ("vehicle.yaml", "vehicle_secondary.yaml", "vehicle_primary.yaml"):
        if (directory / name).exists() and not overwrite:
            raise FileExistsError(directory / name)
    write_vehicle_secondary(directory, overwrite=overwrite)
    write_vehicle_primary(directory, overwrite=overwrite)
    return write_vehicle_codesign(directory, overwrite=overwrite)


def write_vehicle_primary(directory: str | Path, *, overwrite: bool = False) -> Path:
    """Write the primary lateral exports under ``directory/vehicle/`` and
    ``directory/vehicle_primary.yaml``: L1..L6 at the primary lateral position.

    Parameters
    ----------
    directory:
        The example folder.
    overwrite:
        Replace an existing ``vehicle_primary.yaml``.

    Returns
    -------
    pathlib.Path
        The config written.
    """
    directory = Path(directory)
    cfg = directory / "vehicle_primary.yaml"
    if cfg.exists() and not overwrite:
        raise FileExistsError(cfg)
    params = VehicleParameters()
    write_exports(directory / "vehicle", VEHICLE_SPEEDS + STABILITY_SPEEDS, params)
    b, lc = params.b, params.l_c
    points = "\n".join(
        f"  - {{name: V{v:g}, file: vehicle/{export_filename(v)}, speed_m_s: {v:g}}}"
        for v in VEHICLE_SPEEDS
    )
    stab_points = "\n".join(
        f"    - {{name: V{v:g}, file: vehicle/{export_filename(v)}, speed_m_s: {v:g}}}"
        for v in STABILITY_SPEEDS
    )
    cfg.write_text(
        _VEHICLE_YAML.format(
            stab_points=stab_points,
            vstab=STABILITY_SPEEDS[0],
            vtop=max(VEHICLE_SPEEDS),
            vmin=1.1 * max(VEHICLE_SPEEDS),
            conicity=params.conicity,
            f11=params.f11,
            first=export_filename(VEHICLE_SPEEDS[0]),
            points=points,
            p2=2 * b,
            p3=2 * lc,
            p4=2 * lc + 2 * b,
            l=lc,
            kpy=params.k_py_total,
            w11=2 * params.f11,
            w22=2 * params.f22,
        )
        + nonlinear_section(params, max(VEHICLE_SPEEDS), intro=_VEHICLE_NONLINEAR_INTRO)
    )
    return cfg


def write_two_mass(directory: str | Path, *, overwrite: bool = False) -> Path:
    """Write the paper's two-mass system (``two_mass/model.npz``) and ``two_mass.yaml``."""
    directory = Path(directory)
    cfg = directory / "two_mass.yaml"
    if cfg.exists() and not overwrite:
        raise FileExistsError(cfg)
    m1, m2, k1, k2, k3, c1 = 1250.0, 3000.0, 8e5, 9e5, 6.8e5, 6.3e4
    (directory / "two_mass").mkdir(parents=True, exist_ok=True)
    np.savez(
        directory / "two_mass" / "model.npz",
        M0=np.diag([m1, m2]),
        C0=np.array([[c1, -c1], [-c1, c1]]),
        K0=np.array([[k1 + k2, -k2], [-k2, k2 + k3]]),
        B=np.eye(2),
        V=np.array([[1.0], [-1.0]]),
        dof_names=np.array(["mass1", "mass2"]),
        input_names=np.array(["Fs1", "Fs2"]),
    )
    cfg.write_text(_TWO_MASS_YAML)
    return cfg


EXAMPLES: dict[str, Callable[..., Path]] = {"vehicle": write_vehicle, "two_mass": write_two_mass}
"""The examples ``lmopt example NAME`` writes, by name: ``writer(directory, overwrite=...)``
returns the configuration written."""
