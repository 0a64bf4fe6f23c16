"""The reference vehicle's secondary lateral suspension: ``vehicle_secondary.yaml``.

``lmopt example vehicle`` writes, beside the primary-lateral example, exports whose base
lacks the secondary lateral springs and dampers (:func:`write_secondary_exports`) and this
config: the device between each bogie frame and the carbody, with the air spring's lateral
stiffness fixed as its static part, searched over L1..L6 and every network of up to four
elements in parallel with it, for Wd-weighted floor comfort; and the nonlinear contact of
:mod:`lmopt.examples.nonlinear_section` for ``lmopt nonlinear``.
"""

from __future__ import annotations

from pathlib import Path

from lmopt.examples.nonlinear_section import nonlinear_section
from lmopt.examples.vehicle_exports import export_filename, write_secondary_exports
from lmopt.railway.vehicle import VehicleParameters

__all__ = [
    "BUMP_STOP_CLEARANCE_M",
    "SECONDARY_SPEEDS",
    "SECONDARY_STABILITY_SPEEDS",
    "write_vehicle_secondary",
]

SECONDARY_SPEEDS = (30.0, 40.0, 50.0)
"""Operating speeds of the secondary example (m/s): 108 to 180 km/h."""
SECONDARY_STABILITY_SPEEDS = (60.0, 70.0)
"""Exports used only for stability and the critical speed (m/s)."""
BUMP_STOP_CLEARANCE_M = 0.040
"""Assumed secondary lateral bump-stop clearance (m), from the centred position."""
CURVING_ACCELERATION = 0.5
"""Unbalanced lateral acceleration (m/s^2) whose steady offset the clearance must hold."""

_YAML = """\
# Secondary lateral suspension of a four-axle passenger vehicle (lmopt reference
# vehicle: Manchester Benchmark Vehicle 1 parameters, 17 lateral DOFs, linear
# creep forces with conicity {conicity}, f11 = f22 = {f11:.3g} N). Written by
# `lmopt example vehicle`. The exports hold the vehicle with the benchmark's
# primary lateral springs and WITHOUT the secondary lateral springs and dampers;
# V places one device per bogie between the bogie frame and the carbody (both
# sides lumped, at the secondary's height {h_s:g} m above rail, lever arms to
# bogie roll and carbody yaw and roll included). lmopt sees only these numbers.
name: vehicle_secondary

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

location:
  V: V
  device_names: [secondary1, secondary2]

track:
  inputs: [track_y1, track_y2, track_y3, track_y4]
  positions_m: [0.0, {p2:.4g}, {p3:.4g}, {p4:.4g}]   # behind the leading wheelset: 0, 2b, 2l, 2l+2b
  spectrum: {{type: erri_b176, level: low}}

# The air spring's lateral stiffness k_y is a given of the hardware: fixed below.
# L1..L6 keep it as their static part; the enumeration puts every irreducible
# network of up to four springs, dampers and inerters in parallel with it.
networks:
  - L1
  - L2
  - L3
  - L4
  - L5
  - L6
  - enumerate:
      max_elements: 4
      parallel_with: k_y
      # limits an element may approach stay a small fraction of the neighbours
      # (1 kN/m beside the 320 kN/m air spring, 100 Ns/m, 10 kg)
      bounds: {{spring: [1.0e3, 1.0e8], damper: [1.0e2, 1.0e6], inerter: [1.0e1, 1.0e5]}}

outputs:
  # carbody floor (1.0 m above rail, 0.8 m below the carbody CoG) over each bogie and
  # at the centre; the rear end rides worst on this vehicle
  - name: floor_rear
    kind: acceleration
    dofs: {{carbody_y: 1.0, carbody_yaw: {ml:.4g}, carbody_roll: 0.8}}
  - name: floor_front
    kind: acceleration
    dofs: {{carbody_y: 1.0, carbody_yaw: {l:.4g}, carbody_roll: 0.8}}
  - {{name: floor_centre, kind: acceleration, dofs: {{carbody_y: 1.0, carbody_roll: 0.8}}}}
  - {{name: deflection_front, kind: device_deflection, device: secondary1}}
  - {{name: deflection_rear, kind: device_deflection, device: secondary2}}

# The benchmark's secondary lateral suspension: per bogie 2 x {ksy:.4g} N/m and
# 2 x {csy:.4g} Ns/m (both sides lumped).
baseline:
  network: L1
  values: {{k_y: {ky:.6g}, c_s: {cs:.6g}}}

# Stable by a margin at every operating speed, and stable (the critical speed) up to
# 1.1 x the top operating speed. The exports at {vstab} m/s carry no cost: they serve
# stability and, with the others, the speed-parametric model (C(V) = C_a + C_b/V) on
# which every critical speed is computed.
stability:
  min_decay_rate: 0.05      # 1/s, at every operating speed
  critical_speed_min: {vmin:.4g}  # m/s = 1.1 x {vtop:g} m/s
  exports:
{stab_points}

optimisation:
  seed: 2026
  fixed: {{k_y: {ky:.6g}}}    # N/m per bogie: the air springs' lateral stiffness
  bounds:                   # per bogie; an inerter up to 100 t is a bound, not a design
    c_s: [1.0e2, 1.0e6]
    k_s: [1.0e3, 1.0e8]
    b_s: [1.0e1, 1.0e5]
    b_s2: [1.0e1, 1.0e5]
  cost:
    # ride comfort: Wd-weighted RMS lateral floor acceleration over the trailing bogie
    type: track_rms
    outputs: [floor_rear]
    weighting: wd
    f_min_hz: 0.1
    f_max_hz: 20.0
    n_frequencies: 400
  constraints:
    # Secondary lateral travel on random track, both bogies. Bump stops at
    # {clear_mm:g} mm (assumed) less the steady offset in a curve at {acc:g} m/s^2
    # unbalanced acceleration ({offset_mm:.3g} mm with the fixed air-spring stiffness:
    # m_c a / (2 k_y)) leave {room_mm:.3g} mm for the dynamic travel; three standard
    # deviations within it gives the RMS limit.
    - {{type: track_rms, outputs: [deflection_front], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: {rms_max:.4g}}}
    - {{type: track_rms, outputs: [deflection_rear], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: {rms_max:.4g}}}
  report:                   # evaluated for the baseline and each optimum, not optimised
    - {{type: track_rms, outputs: [floor_front], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400}}
    - {{type: track_rms, outputs: [floor_centre], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400}}
  global: {{algorithm: GN_DIRECT_L, max_evaluations: 60, max_time_s: 60}}
  # COBYLA takes the travel limits and the critical speed as constraints itself
  local: {{algorithm: LN_COBYLA, max_evaluations: 80, max_time_s: 60, xtol_rel: 1.0e-4}}

"""


def write_vehicle_secondary(directory: str | Path, *, overwrite: bool = False) -> Path:
    """Write the secondary-lateral exports under ``directory/vehicle/`` and
    ``directory/vehicle_secondary.yaml``.

    Parameters
    ----------
    directory:
        The example folder (the one that holds ``vehicle.yaml``, the co-design).
    overwrite:
        Replace an existing ``vehicle_secondary.yaml``.

    Returns
    -------
    pathlib.Path
        The config written.
    """
    directory = Path(directory)
    cfg = directory / "vehicle_secondary.yaml"
    if cfg.exists() and not overwrite:
        raise FileExistsError(cfg)
    p = VehicleParameters()
    write_secondary_exports(directory / "vehicle", SECONDARY_SPEEDS + SECONDARY_STABILITY_SPEEDS, p)

    def point(v: float, indent: str) -> str:
        name = export_filename(v, secondary=True)
        return f"{indent}- {{name: V{v:g}, file: vehicle/{name}, speed_m_s: {v:g}}}"

    ky = 2.0 * p.k_sy
    offset = p.m_c * CURVING_ACCELERATION / (2.0 * ky)  # two bogies share the carbody's load
    room = BUMP_STOP_CLEARANCE_M - offset
    cfg.write_text(
        _YAML.format(
            conicity=p.conicity,
            f11=p.f11,
            h_s=p.h_s,
            first=export_filename(SECONDARY_SPEEDS[0], secondary=True),
            points="\n".join(point(v, "  ") for v in SECONDARY_SPEEDS),
            stab_points="\n".join(point(v, "    ") for v in SECONDARY_STABILITY_SPEEDS),
            vstab=" and ".join(f"{v:g}" for v in SECONDARY_STABILITY_SPEEDS),
            vtop=max(SECONDARY_SPEEDS),
            vmin=1.1 * max(SECONDARY_SPEEDS),
            p2=2 * p.b,
            p3=2 * p.l_c,
            p4=2 * p.l_c + 2 * p.b,
            l=p.l_c,
            ml=-p.l_c,
            ksy=p.k_sy,
            csy=p.c_sy,
            ky=ky,
            cs=2.0 * p.c_sy,
            clear_mm=1e3 * BUMP_STOP_CLEARANCE_M,
            acc=CURVING_ACCELERATION,
            offset_mm=1e3 * offset,
            room_mm=1e3 * room,
            rms_max=room / 3.0,
        )
        + nonlinear_section(p, max(SECONDARY_SPEEDS))
    )
    return cfg
