# Secondary lateral suspension of a four-axle passenger vehicle (lmopt reference
# vehicle: Manchester Benchmark Vehicle 1 parameters, 17 lateral DOFs, linear
# creep forces with conicity 0.15, f11 = f22 = 1e+07 N). Written by
# `lmopt example vehicle`. The exports hold the vehicle with the benchmark's
# primary lateral springs and WITHOUT the secondary lateral springs and dampers;
# V places one device per bogie between the bogie frame and the carbody (both
# sides lumped, at the secondary's height 1 m above rail, lever arms to
# bogie roll and carbody yaw and roll included). lmopt sees only these numbers.
name: vehicle_secondary

model:
  file: vehicle/vehicle_V30_secondary.mat
  M: M0                     # kg, kg m^2
  C: C0                     # Ns/m (creep damping falls as 1/V: one export per speed)
  K: K0                     # N/m (non-symmetric: creep forces)
  B: B                      # inputs: track alignment at wheelsets 1..4 (m)
  dof_names: dof_names
  input_names: input_names

operating_points:           # 108, 144 and 180 km/h; the cost is the worst of them
  - {name: V30, file: vehicle/vehicle_V30_secondary.mat, speed_m_s: 30}
  - {name: V40, file: vehicle/vehicle_V40_secondary.mat, speed_m_s: 40}
  - {name: V50, file: vehicle/vehicle_V50_secondary.mat, speed_m_s: 50}
aggregate: max

location:
  V: V
  device_names: [secondary1, secondary2]

track:
  inputs: [track_y1, track_y2, track_y3, track_y4]
  positions_m: [0.0, 2.56, 19, 21.56]   # behind the leading wheelset: 0, 2b, 2l, 2l+2b
  spectrum: {type: erri_b176, level: low}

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
      bounds: {spring: [1.0e3, 1.0e8], damper: [1.0e2, 1.0e6], inerter: [1.0e1, 1.0e5]}

outputs:
  # carbody floor (1.0 m above rail, 0.8 m below the carbody CoG) over each bogie and
  # at the centre; the rear end rides worst on this vehicle
  - name: floor_rear
    kind: acceleration
    dofs: {carbody_y: 1.0, carbody_yaw: -9.5, carbody_roll: 0.8}
  - name: floor_front
    kind: acceleration
    dofs: {carbody_y: 1.0, carbody_yaw: 9.5, carbody_roll: 0.8}
  - {name: floor_centre, kind: acceleration, dofs: {carbody_y: 1.0, carbody_roll: 0.8}}
  - {name: deflection_front, kind: device_deflection, device: secondary1}
  - {name: deflection_rear, kind: device_deflection, device: secondary2}

# The benchmark's secondary lateral suspension: per bogie 2 x 1.6e+05 N/m and
# 2 x 3.2e+04 Ns/m (both sides lumped).
baseline:
  network: L1
  values: {k_y: 320000, c_s: 64000}

# Stable by a margin at every operating speed, and stable (the critical speed) up to
# 1.1 x the top operating speed. The exports at 60 and 70 m/s carry no cost: they serve
# stability and, with the others, the speed-parametric model (C(V) = C_a + C_b/V) on
# which every critical speed is computed.
stability:
  min_decay_rate: 0.05      # 1/s, at every operating speed
  critical_speed_min: 55  # m/s = 1.1 x 50 m/s
  exports:
    - {name: V60, file: vehicle/vehicle_V60_secondary.mat, speed_m_s: 60}
    - {name: V70, file: vehicle/vehicle_V70_secondary.mat, speed_m_s: 70}

optimisation:
  seed: 2026
  fixed: {k_y: 320000}    # N/m per bogie: the air springs' lateral stiffness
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
    # 40 mm (assumed) less the steady offset in a curve at 0.5 m/s^2
    # unbalanced acceleration (25 mm with the fixed air-spring stiffness:
    # m_c a / (2 k_y)) leave 15 mm for the dynamic travel; three standard
    # deviations within it gives the RMS limit.
    - {type: track_rms, outputs: [deflection_front], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: 0.005}
    - {type: track_rms, outputs: [deflection_rear], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: 0.005}
  report:                   # evaluated for the baseline and each optimum, not optimised
    - {type: track_rms, outputs: [floor_front], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400}
    - {type: track_rms, outputs: [floor_centre], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400}
  global: {algorithm: GN_DIRECT_L, max_evaluations: 60, max_time_s: 60}
  # COBYLA takes the travel limits and the critical speed as constraints itself
  local: {algorithm: LN_COBYLA, max_evaluations: 80, max_time_s: 60, xtol_rel: 1.0e-4}

# The nonlinear wheel-rail check of the best designs (`lmopt nonlinear RESULTS.h5`): the
# exports' linear creep forces replaced by saturating ones. Rows and maps are in every
# export (lmopt.railway.vehicle_contact): creepages creep_Gx/Gv/Gu; creep_D = the Kalker
# values the export used (2 f11, 2 f22 per wheelset, N); contact_W = V Gv' (the
# generalised force of each row's force); wheel loads = static 5.455e+04 N per wheel
# (the weight over 8 wheels) plus rows of the state: primary vertical springs under
# bogie roll and the roll balance of each wheelset under its linear lateral creep force
# at rail level; flange rows = each wheelset's lateral displacement relative to the rail.
nonlinear:
  creepage: {displacement: creep_Gx, velocity: creep_Gv, input: creep_Gu}
  creep_coefficients: creep_D
  force_map: contact_W
  wheel_loads: {static: wheel_load_static, displacement: wheel_load_Gx,
    velocity: wheel_load_Gv}
  # clearance: assumed, 7-9 mm for new profiles (Iwnicki (ed.), Handbook of Railway
  # Vehicle Dynamics); stiffness: assumed, order 1e7 N/m (textbook dead-band models)
  flange: {displacement: flange_Gx, input: flange_Gu, force_map: flange_W,
    clearance_m: 0.0075, stiffness_n_m: 1e+07}
  friction_coefficient: 0.3    # assumed: low end of dry rail (0.3-0.4; wet 0.1-0.2)
  creep_law: polach           # Polach, VSD Suppl. 33 (1999), without spin; or shen_hedrick_elkins
  kalker_load_exponent: 0.6667  # Hertz: contact area a b ~ Q^(2/3), f = G a b C
  # No rolling_radius_difference table: the conicity 0.15 stays linear (the benchmark's
  # real profiles are not shipped); give {file, conicity, r0_m} to use one.
  time_step_s: 0.001
  comfort: {track_length_m: 2000, seed: 2026}   # a seeded track of the config's spectrum
  critical_speed: {stop_m_s: 20, step_m_s: 2, disturbance_m: 0.006, settle_s: 10,
    step_s: 5, window_s: 1, amplitude_tol_m: 2.0e-4}   # start: 2 steps above the linear one
  # the paper's test: a lateral force on the leading wheelset for the 1st second and the
  # opposite force for the 6th; carbody lateral displacement, linear against nonlinear
  step_test: {forces_n: [1.0e4, 1.0e5], wheelset: 1, output: carbody_y,
    speed_m_s: 50, duration_s: 12}
