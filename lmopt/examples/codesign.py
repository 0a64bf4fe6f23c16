"""Primary and secondary lateral suspension chosen together: ``vehicle.yaml``.

``lmopt example vehicle`` writes, beside the one-group examples (``vehicle_primary.yaml``,
``vehicle_secondary.yaml``), exports whose base lacks
BOTH lateral suspensions (:func:`~lmopt.examples.vehicle_exports.write_codesign_exports`)
and this config of two device groups: the primary lateral ``k_y || c`` per wheelset with
free values (its stiffness trades ride comfort against curving and random-track wear and
the critical speed), and the secondary lateral device per bogie searched over L1..L6 with
the air spring's lateral stiffness fixed. The cost is Wd-weighted floor comfort; the
random-track wear of the leading wheelset is the weight-0 term that
``optimisation.pareto_points`` sweeps, giving each design's comfort-against-wear front;
and the nonlinear contact of :mod:`lmopt.examples.nonlinear_section` for ``lmopt
nonlinear``.
"""

from __future__ import annotations

from pathlib import Path

from lmopt.examples.nonlinear_section import nonlinear_section
from lmopt.examples.secondary import (
    BUMP_STOP_CLEARANCE_M,
    CURVING_ACCELERATION,
    SECONDARY_SPEEDS,
    SECONDARY_STABILITY_SPEEDS,
)
from lmopt.examples.vehicle_exports import export_filename, write_codesign_exports
from lmopt.railway.vehicle import VehicleParameters

__all__ = ["PRIMARY_DEFLECTION_RMS_MAX_M", "write_vehicle_codesign"]

PRIMARY_DEFLECTION_RMS_MAX_M = 3.5e-4
"""RMS primary lateral deflection limit of the leading wheelset on random track (m), as
``vehicle_primary.yaml``'s."""

_YAML = """\
# Primary and secondary lateral suspension of a four-axle passenger vehicle chosen
# together (lmopt reference vehicle: Manchester Benchmark Vehicle 1 parameters, 17
# lateral DOFs, linear creep forces with conicity {conicity}, f11 = f22 = {f11:.3g} N).
# Written by `lmopt example vehicle`. The exports hold the vehicle WITHOUT the primary
# lateral springs AND WITHOUT the secondary lateral springs and dampers; V_primary places
# one device per wheelset, V one per bogie (both sides lumped; lever arms included).
# Two device groups: a design is one network per group (docs/groups.md).
name: vehicle

model:
  file: vehicle/{first}
  M: M0                     # kg, kg m^2
  C: C0                     # Ns/m (creep damping falls as 1/V: one export per speed)
  K: K0                     # N/m (non-symmetric: creep forces)
  B: B                      # inputs: track alignment at wheelsets 1..4 (m)
  dof_names: dof_names
  input_names: input_names

operating_points:           # 108, 144 and 180 km/h; the cost is the worst of them
{points}
aggregate: max

groups:
  # The primary lateral per wheelset: a spring and a bush damping, both free. Its
  # stiffness sets the critical speed (stability.critical_speed_min below) and the
  # wheelsets' steering, so comfort, wear and stability trade against each other.
  - name: primary
    location:
      V: V_primary
      device_names: [wheelset1, wheelset2, wheelset3, wheelset4]
    networks:
      - name: KC
        description: primary lateral spring and bush damping in parallel
        expression: k_y || c
        elements:
          k_y: {{type: spring, value: {kpy:.6g}, bounds: [1.0e6, 2.0e7]}}
          c: {{type: damper, value: 1.0e4, bounds: [1.0e2, 1.0e6]}}
    # the benchmark's primary lateral stiffness with a small bush damping (assumed)
    baseline: {{network: KC, values: {{k_y: {kpy:.6g}, c: 1.0e4}}}}
  # The secondary lateral per bogie: the air spring's lateral stiffness k_y fixed,
  # L1..L6 searched around it.
  - name: secondary
    location:
      V: V
      device_names: [bogie1, bogie2]
    networks: [L1, L2, L3, L4, L5, L6]
    fixed: {{k_y: {ky:.6g}}}  # N/m per bogie: the air springs' lateral stiffness
    bounds:
      c_s: [1.0e2, 1.0e6]
      k_s: [1.0e3, 1.0e8]
      b_s: [1.0e1, 1.0e5]
      b_s2: [1.0e1, 1.0e5]
    # the benchmark's secondary lateral: 2 x {ksy:.4g} N/m and 2 x {csy:.4g} Ns/m
    baseline: {{network: L1, values: {{k_y: {ky:.6g}, c_s: {cs:.6g}}}}}

track:
  inputs: [track_y1, track_y2, track_y3, track_y4]
  positions_m: [0.0, {p2:.4g}, {p3:.4g}, {p4:.4g}]   # behind the leading wheelset: 0, 2b, 2l, 2l+2b
  spectrum: {{type: erri_b176, level: low}}

outputs:
  # carbody floor (1.0 m above rail, 0.8 m below the carbody CoG) over each bogie and
  # at the centre
  - name: floor_rear
    kind: acceleration
    dofs: {{carbody_y: 1.0, carbody_yaw: {ml:.4g}, carbody_roll: 0.8}}
  - name: floor_front
    kind: acceleration
    dofs: {{carbody_y: 1.0, carbody_yaw: {l:.4g}, carbody_roll: 0.8}}
  - {{name: floor_centre, kind: acceleration, dofs: {{carbody_y: 1.0, carbody_roll: 0.8}}}}
  - {{name: secondary_front, kind: device_deflection, device: secondary.bogie1}}
  - {{name: secondary_rear, kind: device_deflection, device: secondary.bogie2}}
  - {{name: primary1, kind: device_deflection, device: primary.wheelset1}}
  # wheel-rail creepages of the leading wheelset: rows exported with each speed's matrices
  - {{name: gamma_x1, kind: combination, rows: {{displacement: creep_Gx, velocity: creep_Gv,
      input: creep_Gu}}, row: gamma_x1, row_names: creep_names}}
  - {{name: gamma_y1, kind: combination, rows: {{displacement: creep_Gx, velocity: creep_Gv,
      input: creep_Gu}}, row: gamma_y1, row_names: creep_names}}

# Stable by a margin at every operating speed, and stable (the critical speed) up to
# 1.1 x the top operating speed: a soft primary lateral spring cannot pass. The exports
# at {vstab} m/s carry no cost: they serve stability and the speed-parametric model.
stability:
  min_decay_rate: 0.05      # 1/s, at every operating speed
  critical_speed_min: {vmin:.4g}  # m/s = 1.1 x {vtop:g} m/s
  exports:
{stab_points}

optimisation:
  seed: 2026
  pareto_points: 5          # every design's front between comfort and wear
  cost:
    # ride comfort: Wd-weighted RMS lateral floor acceleration over the trailing bogie
    - {{type: track_rms, outputs: [floor_rear], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, weight: 1.0}}
    # wear: T-gamma of the leading wheelset on random track (N), 2 f11 gamma_x^2 +
    # 2 f22 gamma_y^2 averaged under the track; weight 0 here, swept by pareto_points
    - {{type: track_wear, outputs: [gamma_x1, gamma_y1], coefficients: [{w11:.6g}, {w22:.6g}],
        f_min_hz: 0.1, f_max_hz: 20.0, n_frequencies: 400, weight: 0.0}}
  constraints:
    # secondary lateral travel (bump stops at {clear_mm:g} mm, assumed, less the steady
    # curving offset at {acc:g} m/s^2 with the air springs: three standard deviations
    # within it) and the primary lateral deflection of the leading wheelset (m RMS)
    - {{type: track_rms, outputs: [secondary_front], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: {rms_max:.4g}}}
    - {{type: track_rms, outputs: [secondary_rear], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: {rms_max:.4g}}}
    - {{type: track_rms, outputs: [primary1], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: {pmax:.4g}}}
  report:                   # evaluated for the baseline and each optimum, not optimised
    - {{type: track_wear, outputs: [gamma_x1, gamma_y1], coefficients: [{w11:.6g}, {w22:.6g}],
        f_min_hz: 0.1, f_max_hz: 20.0, n_frequencies: 400}}
    - {{type: track_rms, outputs: [floor_front], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400}}
  # five to seven free values across the two groups: larger budgets than the one-group
  # examples. L6's cost has several basins (0.086 to 0.092 m/s^2); 200 global evaluations
  # leave the search in a worse one. The whole run, fronts included, takes about 5 min
  # with -j 2 on a quiet 2-core machine.
  global: {{algorithm: GN_DIRECT_L, max_evaluations: 700, max_time_s: 120}}
  # COBYLA takes the travel limits and the critical speed as constraints itself
  local: {{algorithm: LN_COBYLA, max_evaluations: 500, max_time_s: 120, xtol_rel: 1.0e-4}}

# Steady curving (static solve with each group's static stiffness): leading wheelset
curving:
  radius_m: 1000.0
  unbalanced_acceleration: {acc:g}    # m/s^2 (cant deficiency)
  forces: curve_F
  outputs:
    - {{name: aoa1, rows: {{displacement: aoa_G}}, row: 1, curve_terms: aoa_r, unit: rad}}
    - {{name: gamma_x1, rows: {{displacement: creep_Gx}}, row: 1, curve_terms: curve_Gr}}
    - {{name: gamma_y1, rows: {{displacement: creep_Gx}}, row: 2, curve_terms: curve_Gr}}
  tgamma: {{outputs: [gamma_x1, gamma_y1], coefficients: [{w11:.6g}, {w22:.6g}]}}
"""


def write_vehicle_codesign(directory: str | Path, *, overwrite: bool = False) -> Path:
    """Write the co-design exports under ``directory/vehicle/`` and
    ``directory/vehicle.yaml``.

    Parameters
    ----------
    directory:
        The example folder.
    overwrite:
        Replace an existing ``vehicle.yaml``.

    Returns
    -------
    pathlib.Path
        The config written.
    """
    directory = Path(directory)
    cfg = directory / "vehicle.yaml"
    if cfg.exists() and not overwrite:
        raise FileExistsError(cfg)
    p = VehicleParameters()
    write_codesign_exports(directory / "vehicle", SECONDARY_SPEEDS + SECONDARY_STABILITY_SPEEDS, p)

    def point(v: float, indent: str) -> str:
        name = export_filename(v, codesign=True)
        return f"{indent}- {{name: V{v:g}, file: vehicle/{name}, speed_m_s: {v:g}}}"

    ky = 2.0 * p.k_sy
    offset = p.m_c * CURVING_ACCELERATION / (2.0 * ky)
    cfg.write_text(
        _YAML.format(
            conicity=p.conicity,
            f11=p.f11,
            first=export_filename(SECONDARY_SPEEDS[0], codesign=True),
            points="\n".join(point(v, "  ") for v in SECONDARY_SPEEDS),
            stab_points="\n".join(point(v, "    ") for v in SECONDARY_STABILITY_SPEEDS),
            vstab=" and ".join(f"{v:g}" for v in SECONDARY_STABILITY_SPEEDS),
            vtop=max(SECONDARY_SPEEDS),
            vmin=1.1 * max(SECONDARY_SPEEDS),
            kpy=p.k_py_total,
            ky=ky,
            ksy=p.k_sy,
            csy=p.c_sy,
            cs=2.0 * p.c_sy,
            p2=2 * p.b,
            p3=2 * p.l_c,
            p4=2 * p.l_c + 2 * p.b,
            l=p.l_c,
            ml=-p.l_c,
            w11=2 * p.f11,
            w22=2 * p.f22,
            clear_mm=1e3 * BUMP_STOP_CLEARANCE_M,
            acc=CURVING_ACCELERATION,
            rms_max=(BUMP_STOP_CLEARANCE_M - offset) / 3.0,
            pmax=PRIMARY_DEFLECTION_RMS_MAX_M,
        )
        + nonlinear_section(p, max(SECONDARY_SPEEDS))
    )
    return cfg
