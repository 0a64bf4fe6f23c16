# Primary and secondary lateral suspension of a four-axle passenger vehicle chosen
# together (lmopt reference vehicle: Manchester Benchmark Vehicle 1 parameters, 17
# lateral DOFs, linear creep forces with conicity 0.15, f11 = f22 = 1e+07 N).
# Written by `lmopt example vehicle`. The exports hold the vehicle WITHOUT the primary
# lateral springs AND WITHOUT the secondary lateral springs and dampers; V_primary places
# one device per wheelset, V one per bogie (both sides lumped; lever arms included).
# Two device groups: a design is one network per group (docs/groups.md).
name: vehicle

model:
  file: vehicle/vehicle_V30_codesign.mat
  M: M0                     # kg, kg m^2
  C: C0                     # Ns/m (creep damping falls as 1/V: one export per speed)
  K: K0                     # N/m (non-symmetric: creep forces)
  B: B                      # inputs: track alignment at wheelsets 1..4 (m)
  dof_names: dof_names
  input_names: input_names

operating_points:           # 108, 144 and 180 km/h; the cost is the worst of them
  - {name: V30, file: vehicle/vehicle_V30_codesign.mat, speed_m_s: 30}
  - {name: V40, file: vehicle/vehicle_V40_codesign.mat, speed_m_s: 40}
  - {name: V50, file: vehicle/vehicle_V50_codesign.mat, speed_m_s: 50}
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
          k_y: {type: spring, value: 7.768e+06, bounds: [1.0e6, 2.0e7]}
          c: {type: damper, value: 1.0e4, bounds: [1.0e2, 1.0e6]}
    # the benchmark's primary lateral stiffness with a small bush damping (assumed)
    baseline: {network: KC, values: {k_y: 7.768e+06, c: 1.0e4}}
  # The secondary lateral per bogie: the air spring's lateral stiffness k_y fixed,
  # L1..L6 searched around it.
  - name: secondary
    location:
      V: V
      device_names: [bogie1, bogie2]
    networks: [L1, L2, L3, L4, L5, L6]
    fixed: {k_y: 320000}  # N/m per bogie: the air springs' lateral stiffness
    bounds:
      c_s: [1.0e2, 1.0e6]
      k_s: [1.0e3, 1.0e8]
      b_s: [1.0e1, 1.0e5]
      b_s2: [1.0e1, 1.0e5]
    # the benchmark's secondary lateral: 2 x 1.6e+05 N/m and 2 x 3.2e+04 Ns/m
    baseline: {network: L1, values: {k_y: 320000, c_s: 64000}}

track:
  inputs: [track_y1, track_y2, track_y3, track_y4]
  positions_m: [0.0, 2.56, 19, 21.56]   # behind the leading wheelset: 0, 2b, 2l, 2l+2b
  spectrum: {type: erri_b176, level: low}

outputs:
  # carbody floor (1.0 m above rail, 0.8 m below the carbody CoG) over each bogie and
  # at the centre
  - name: floor_rear
    kind: acceleration
    dofs: {carbody_y: 1.0, carbody_yaw: -9.5, carbody_roll: 0.8}
  - name: floor_front
    kind: acceleration
    dofs: {carbody_y: 1.0, carbody_yaw: 9.5, carbody_roll: 0.8}
  - {name: floor_centre, kind: acceleration, dofs: {carbody_y: 1.0, carbody_roll: 0.8}}
  - {name: secondary_front, kind: device_deflection, device: secondary.bogie1}
  - {name: secondary_rear, kind: device_deflection, device: secondary.bogie2}
  - {name: primary1, kind: device_deflection, device: primary.wheelset1}
  # wheel-rail creepages of the leading wheelset: rows exported with each speed's matrices
  - {name: gamma_x1, kind: combination, rows: {displacement: creep_Gx, velocity: creep_Gv,
      input: creep_Gu}, row: gamma_x1, row_names: creep_names}
  - {name: gamma_y1, kind: combination, rows: {displacement: creep_Gx, velocity: creep_Gv,
      input: creep_Gu}, row: gamma_y1, row_names: creep_names}

# Stable by a margin at every operating speed, and stable (the critical speed) up to
# 1.1 x the top operating speed: a soft primary lateral spring cannot pass. The exports
# at 60 and 70 m/s carry no cost: they serve stability and the speed-parametric model.
stability:
  min_decay_rate: 0.05      # 1/s, at every operating speed
  critical_speed_min: 55  # m/s = 1.1 x 50 m/s
  exports:
    - {name: V60, file: vehicle/vehicle_V60_codesign.mat, speed_m_s: 60}
    - {name: V70, file: vehicle/vehicle_V70_codesign.mat, speed_m_s: 70}

optimisation:
  seed: 2026
  pareto_points: 5          # every design's front between comfort and wear
  cost:
    # ride comfort: Wd-weighted RMS lateral floor acceleration over the trailing bogie
    - {type: track_rms, outputs: [floor_rear], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, weight: 1.0}
    # wear: T-gamma of the leading wheelset on random track (N), 2 f11 gamma_x^2 +
    # 2 f22 gamma_y^2 averaged under the track; weight 0 here, swept by pareto_points
    - {type: track_wear, outputs: [gamma_x1, gamma_y1], coefficients: [2e+07, 2e+07],
        f_min_hz: 0.1, f_max_hz: 20.0, n_frequencies: 400, weight: 0.0}
  constraints:
    # secondary lateral travel (bump stops at 40 mm, assumed, less the steady
    # curving offset at 0.5 m/s^2 with the air springs: three standard deviations
    # within it) and the primary lateral deflection of the leading wheelset (m RMS)
    - {type: track_rms, outputs: [secondary_front], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: 0.005}
    - {type: track_rms, outputs: [secondary_rear], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: 0.005}
    - {type: track_rms, outputs: [primary1], weighting: none, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400, max: 0.00035}
  report:                   # evaluated for the baseline and each optimum, not optimised
    - {type: track_wear, outputs: [gamma_x1, gamma_y1], coefficients: [2e+07, 2e+07],
        f_min_hz: 0.1, f_max_hz: 20.0, n_frequencies: 400}
    - {type: track_rms, outputs: [floor_front], weighting: wd, f_min_hz: 0.1,
        f_max_hz: 20.0, n_frequencies: 400}
  # five to seven free values across the two groups: larger budgets than the one-group
  # examples. L6's cost has several basins (0.086 to 0.092 m/s^2); 200 global evaluations
  # leave the search in a worse one. The whole run, fronts included, takes about 5 min
  # with -j 2 on a quiet 2-core machine.
  global: {algorithm: GN_DIRECT_L, max_evaluations: 700, max_time_s: 120}
  # COBYLA takes the travel limits and the critical speed as constraints itself
  local: {algorithm: LN_COBYLA, max_evaluations: 500, max_time_s: 120, xtol_rel: 1.0e-4}

# Steady curving (static solve with each group's static stiffness): leading wheelset
curving:
  radius_m: 1000.0
  unbalanced_acceleration: 0.5    # m/s^2 (cant deficiency)
  forces: curve_F
  outputs:
    - {name: aoa1, rows: {displacement: aoa_G}, row: 1, curve_terms: aoa_r, unit: rad}
    - {name: gamma_x1, rows: {displacement: creep_Gx}, row: 1, curve_terms: curve_Gr}
    - {name: gamma_y1, rows: {displacement: creep_Gx}, row: 2, curve_terms: curve_Gr}
  tgamma: {outputs: [gamma_x1, gamma_y1], coefficients: [2e+07, 2e+07]}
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
