"""The ``nonlinear:`` section of the reference vehicle's configurations.

The same contact (Polach's law, the flange dead band, the wheel loads of the exports'
rows) for every example built on :mod:`lmopt.railway.vehicle`; each value's source is
written beside it.
"""

from __future__ import annotations

from lmopt.railway.vehicle import VehicleParameters
from lmopt.railway.vehicle_contact import CONTACT_DEFAULTS, static_wheel_load

__all__ = ["nonlinear_section"]

_INTRO = """\
# The nonlinear wheel-rail check of the best designs (`lmopt nonlinear RESULTS.h5`): the
# exports' linear creep forces replaced by saturating ones. Rows and maps are in every
# export (lmopt.railway.vehicle_contact): creepages creep_Gx/Gv/Gu; creep_D = the Kalker
# values the export used (2 f11, 2 f22 per wheelset, N); contact_W = V Gv' (the
"""
"""The comment that opens the section (what the check does, what the rows are)."""

_BODY = """\
# generalised force of each row's force); wheel loads = static {q0:.4g} N per wheel
# (the weight over 8 wheels) plus rows of the state: primary vertical springs under
# bogie roll and the roll balance of each wheelset under its linear lateral creep force
# at rail level; flange rows = each wheelset's lateral displacement relative to the rail.
nonlinear:
  creepage: {{displacement: creep_Gx, velocity: creep_Gv, input: creep_Gu}}
  creep_coefficients: creep_D
  force_map: contact_W
  wheel_loads: {{static: wheel_load_static, displacement: wheel_load_Gx,
    velocity: wheel_load_Gv}}
  # clearance: assumed, 7-9 mm for new profiles (Iwnicki (ed.), Handbook of Railway
  # Vehicle Dynamics); stiffness: assumed, order 1e7 N/m (textbook dead-band models)
  flange: {{displacement: flange_Gx, input: flange_Gu, force_map: flange_W,
    clearance_m: {clearance:g}, stiffness_n_m: {kflange:.3g}}}
  friction_coefficient: {mu:g}    # assumed: low end of dry rail (0.3-0.4; wet 0.1-0.2)
  creep_law: {law}           # Polach, VSD Suppl. 33 (1999), without spin; or shen_hedrick_elkins
  kalker_load_exponent: {expo:.4g}  # Hertz: contact area a b ~ Q^(2/3), f = G a b C
  # No rolling_radius_difference table: the conicity {conicity} stays linear (the benchmark's
  # real profiles are not shipped); give {{file, conicity, r0_m}} to use one.
  time_step_s: 0.001
  comfort: {{track_length_m: 2000, seed: 2026}}   # a seeded track of the config's spectrum
  critical_speed: {{stop_m_s: 20, step_m_s: 2, disturbance_m: 0.006, settle_s: 10,
    step_s: 5, window_s: 1, amplitude_tol_m: 2.0e-4}}   # start: 2 steps above the linear one
  # the paper's test: a lateral force on the leading wheelset for the 1st second and the
  # opposite force for the 6th; carbody lateral displacement, linear against nonlinear
  step_test: {{forces_n: [1.0e4, 1.0e5], wheelset: 1, output: carbody_y,
    speed_m_s: {vtop:g}, duration_s: 12}}
"""


def nonlinear_section(params: VehicleParameters, step_speed_m_s: float, intro: str = _INTRO) -> str:
    """The YAML text of the ``nonlinear:`` section, with its comments.

    Parameters
    ----------
    params:
        The vehicle's parameters (static wheel load, conicity).
    step_speed_m_s:
        Speed of the step test (m/s): the top operating speed.
    intro:
        The opening comment lines, up to ``# generalised force``; a config may word them
        for its own context.

    Returns
    -------
    str
        The section, ending in a newline.
    """
    return intro + _BODY.format(
        q0=static_wheel_load(params),
        clearance=CONTACT_DEFAULTS["flange_clearance_m"][0],
        kflange=CONTACT_DEFAULTS["flange_stiffness_n_m"][0],
        mu=CONTACT_DEFAULTS["friction_coefficient"][0],
        law=CONTACT_DEFAULTS["creep_law"][0],
        expo=CONTACT_DEFAULTS["kalker_load_exponent"][0],
        conicity=params.conicity,
        vtop=step_speed_m_s,
    )
