# trunkdyn study parameters. Defaults are the dissertation's choices; each line says its
# unit and source. DVC tracks these sections, so changing one value reruns only the
# stages that depend on it. Remove a key to fall back to the library default.
# Every key is a keyword argument of the library function it feeds; the one definition of
# the defaults, types and ranges is lib/trunkdyn/config/sections.py (`trunkdyn params` prints
# this file).

# The cohort of the stability study (Ch. 3: ten subjects, five men and five women; fatigue x
# task (asymmetry) x pelvis (lower-limb constraint), 2 replicates each).
cohort:
  subjects: [S01, S02, S03, S04, S05, S06, S07, S08, S09, S10] # names S01..S10 (SYNTHETIC cohort)
  conditions: [before_symmetric_constrained, before_symmetric_free, before_asymmetric_constrained, before_asymmetric_free, after_symmetric_constrained, after_symmetric_free, after_asymmetric_constrained, after_asymmetric_free]

# Sensor rotations to the series x(t) (Chapter 3, "Analysis"; trunkdyn.kinematics).
preprocess:
  cutoff_hz: 10.0          # Hz, low-pass cut-off (Ch. 3: 10 Hz Butterworth)
  order: 2                 # filter order (Ch. 3: 2nd order; Appendix B butter(2, fc/fn))
  drop_first: 5            # cycles removed at the start (Ch. 3)
  keep: 20                 # cycles analysed (Ch. 3: "6000 data points per 20 movement cycles")
  drop_last: 5             # cycles removed at the end (Ch. 3)
  n_samples: 6000          # samples of the kept cycles after resampling (Ch. 3, Appendix B)
  # s, cycle period for cycle detection; null = detected from the flexion angle
  # (autocorrelation); the dissertation's metronome: 2.0 (Ch. 3: 30 cycles per minute)
  cycle_period_s: null
  angles: relative         # relative (T10 in S1 frame) | appendix_b (difference of Euler angles)
  # s, longest gap (missing frames x sampling interval) filled by a cubic spline in C3D
  # marker trajectories or segment angles (trunkdyn choice)
  max_gap_s: 0.1
  # mm, largest change of a distance between two markers of one segment (thorax, pelvis,
  # sensor) from its median over the recording; a frame beyond it is a gap
  # (trunkdyn.segments.rigidity; trunkdyn choice: about 9x the largest change in the shared
  # real recordings, 3.3 mm, docs/decisions.md, "Marker quality")
  rigid_tolerance_mm: 30.0

# Delay embedding and Rosenstein's λmax (Chapters 2-3; trunkdyn.stability).
stability:
  dt_s: 0.006666666666666667 # s per resampled sample (Appendix B: time = sample/150)
  dim: 6                   # embedding dimension n (Ch. 3: n = 6)
  delay_samples: 30        # samples, Td = 200 ms at 1/150 s (Ch. 3)
  theiler_samples: null    # samples; null = mean period of the series (Rosenstein et al. 1993)
  horizon_s: 4.0           # s, length of the divergence curve (Appendix B plots 0-4)
  fit_s: [0.0, 1.5]        # s, least-squares fit window (Appendix B: time <= 1.5)
  cycle_period_s: 2.0      # s, for lambda per cycle (Ch. 3: 30 cycles per minute)
  # nearest-neighbour pool: all = every delay vector, each step averaging the pairs still in
  # the series (Rosenstein et al. 1993); followable = only vectors followable for the whole
  # horizon (nolds, neurokit2)
  neighbours: all
  # False nearest neighbours (Kennel et al. 1992; trunkdyn.stability.fnn_dimension).
  fnn:
    max_dim: 10              # largest dimension examined by false nearest neighbours
    rtol: 15.0               # criterion 1 threshold (Kennel et al. 1992)
    atol: 2.0                # criterion 2 threshold (Kennel et al. 1992)
    threshold: 0.01          # fraction of false neighbours counted as zero (trunkdyn choice)
  # Average mutual information and its first minimum (trunkdyn.stability.ami_delay).
  ami:
    bins: 16                 # histogram partitions of the AMI estimate (TISEAN default)
    smooth: 9                # lags of the moving average before the AMI minimum (trunkdyn choice)

# λmax and the fatigue ANOVA for other n, Td and fit windows, one at a time around the
# stability section's values (Ch. 3, Discussion: n = 6 and Td = 200 ms were fixed for every
# trial although each trial's own values varied). trunkdyn.sensitivity.
sensitivity:
  dims: [3, 4, 5, 6, 7, 8] # embedding dimension n (Ch. 3: FNN dimensions 3-7)
  delays_samples: [10, 20, 30, 40, 60, 100] # samples at 1/150 s = 67-667 ms (Ch. 3: 30 = 200 ms)
  fit_start_ms: [0, 250, 500] # ms, fit window start, with the default end
  fit_end_ms: [500, 1000, 1500, 2000, 3000] # ms, fit window end, with the default start (<= horizon)
  # s, horizon of the divergence curve, with the default n, Td and fit (>= its end)
  horizons_s: [1.5, 2.0, 4.0, 6.0]
  neighbour_pools: [all, followable] # stability.neighbours compared at every horizon
  grid: true               # also every dims x delays_samples pair (default fit)

# SYNTHETIC cohort model (lib/trunkdyn/synth/cohort.py documents every term).
synth:
  seed: 20080901
  duration_s: 60.0         # s per trial (Ch. 3: one minute)
  fs_hz: 100.0             # Hz (Ch. 3)
  lambda_base: 0.87        # 1/s, local divergence rate before fatigue (Ch. 3 mean)
  lambda_subject_cv: 0.1   # between-subject SD of ln(lambda)
  fatigue_effect: 0.6      # relative increase of the local divergence rate when fatigued
  task_effect: 0.0         # relative change for asymmetric trials (none built in)
  pelvis_effect: 0.0       # relative change for free-pelvis trials (none built in)
  contraction_per_s: 10.0  # 1/s, contraction at the upright contact (sphere, Ch. 3)
  contact_width: 0.6       # rad, width of the contact phase
  deviation_deg: [6.0, 3.0, 3.0] # deg, variability entering flexion, bend, twist
  flexion_deg: 60.0        # deg (Ch. 3: target at 60 degrees of trunk flexion)
  flexion_sd_deg: 5.0      # deg, between subjects
  period_range_s: [1.86, 1.92] # s, pace slightly ahead of the 2-s metronome
  amp_cv: 0.0              # cycle-to-cycle amplitude variation
  phase_sd: 0.05           # rad, metronome-tracking phase error
  phase_tau: 2.0           # s, its correlation time
  asym_bend_deg: 8.0       # deg, lateral bend of the one-handed reach
  asym_twist_deg: 15.0     # deg, axial twist of the one-handed reach
  sym_bend_deg: 1.0
  sym_twist_deg: 1.0
  pelvis_free_deg: 25.0    # deg, pelvic flexion free standing
  pelvis_fixed_deg: 3.0    # deg, pelvic flexion when strapped
  noise_deg: 0.1           # deg, sensor orientation noise per axis

# The 18-DOF sagittal trunk model (Chapters 5-6; lib/trunkdyn/model documents every term).
model:
  # dissertation: the model of Chapters 5-6 with the values below; anatomical: the same with
  # the fields of model.anatomical in place of head_arms, passive_tissues, sacral_slope_deg,
  # the disc springs (Model.resolved) and muscle_forces.jerk_weight (Config.resolved)
  profile: dissertation
  # The values the anatomical profile sets (``model.profile: anatomical``): the model of the
  # dissertation with the anatomy it leaves out, each value from a cited source.
  anatomical:
    # deg, incline of the S1 end plate: 41 +- 8.4 deg, mean of 300 asymptomatic adults
    # (Vialle et al. 2005, J Bone Joint Surg Am 87: 260-267)
    sacral_slope_deg: 41.0
    # head-neck and both arms on the thorax (de Leva 1996, J Biomech 29: 1223-1230, Table 4,
    # males)
    head_arms: true
    # posterior ligaments (Pintar et al. 1992, J Biomech 25: 1351) and the muscles' passive
    # force-length (Thelen 2003)
    passive_tissues: true
    # N/m, axial disc spring: in-vitro lumbar discs 0.19-3.66 MN/m (Izambert et al. 2003,
    # Eur Spine J 12: 562-566, dynamic tests after preload); the stiffnesses of lumbar
    # segments about double from 0 to 500 N preload (Gardner-Morse & Stokes 2004, J Biomech
    # 37: 205-212), the range the discs carry in this task
    k_axial_N_m: 1500000.0
    # N/m, shear disc spring: 53-140 N/mm for 14 lumbar segments under anterior-posterior
    # shear (Miller et al. 1986, J Biomech 19: 79-84); the lower part of the range, since
    # the posterior elements the segments included are modelled apart (passive_tissues)
    k_shear_N_m: 100000.0
    # W s^6/m^2, muscle_forces.jerk_weight for this profile: at the dissertation profile's
    # 0.1 the accelerations of subjects 3 and 5 still alternate at 33 and 40 % of the steps,
    # at 1.0 those of all five at 13-27 % for 1.7-4.8 % more metabolic power (trunkdyn
    # choice, measured: docs/decisions.md, 'The anatomical profile')
    jerk_weight: 1.0
  # modelled subjects of the dissertation's five (Table 6.1; default all five, each of which
  # solves in both schemes with the default model: notebook 6, docs/decisions.md)
  subjects: [1, 2, 3, 4, 5]
  gravity_m_s2: 9.81       # m/s^2 (reproduces Appendix C's standing compression)
  # Stiffness and damping of every disc, the same for all six (Ch. 6, "Model"; eqs. 5.4-5.6,
  # trunkdyn.model.discs).
  discs:
    k_axial_N_m: 200000.0    # N/m, axial spring (Ch. 6: 200 N/mm; Izambert et al. 2003)
    k_shear_N_m: 150000.0    # N/m, shear spring (Ch. 6: 150 N/mm; Costi et al. 2008)
    k_rot_N_m_rad: 50.0      # N·m/rad, rotational spring (Ch. 6; Stokes et al. 2002)
    c_axial_N_s_m: 2000.0    # N·s/m, axial damper (Ch. 6: 2 N·s/mm)
    c_shear_N_s_m: 1500.0    # N·s/m, shear damper (Ch. 6: 1.5 N·s/mm)
    c_rot_N_m_s_rad: 0.5     # N·m·s/rad, rotational damper (Ch. 6)
  # The Hill-type muscle of eq. 5.10 (trunkdyn.model.actuation).
  hill:
    stress_Pa: 460000.0      # Pa, maximal muscle stress (eq. 5.10: 46 N/cm^2; Gardner-Morse et al. 1995)
    stiffness_gain: 10.0     # eq. 5.10 q, dimensionless (Cholewicki & McGill 1996)
    damping_gain_s: 0.5      # s, eq. 5.10 c (slope of Hill's 1938 force-velocity curve)
    # width w of the smooth clamp g+ = (g + sqrt(g^2 + w^2))/2 of eq. 5.10's factor g = 1 +
    # q*strain + c*rate, so that no muscle pushes (trunkdyn fix; 0: eq. 5.10 as printed,
    # negative tension below 10 % shortening)
    slack_width: 0.01
    # length term of eq. 5.10's factor: linear (1 + q*strain, as printed: a fascicle 10 %
    # shorter than its rest length has no force) or active_floor (default; trunkdyn fix: the
    # smooth maximum of 1 + q*strain and the active force-length curve exp(-strain^2/gamma)
    # of Thelen 2003, eq. 3, with L_o as optimal length), with which every model subject's
    # cycle solves (docs/decisions.md, 'Active force-length floor')
    force_length: active_floor
    # gamma of the active force-length curve exp(-(L/L_o - 1)^2/gamma) (Thelen 2003, eq. 3:
    # 0.45)
    active_shape: 0.45
  # posture at which the disc springs are unloaded (rest lengths, eqs. 5.7-5.9), one rule
  # for every subject: standing (the subject's own standing posture: the first posture of a
  # cycle, which starts from the upright stance of Chapter 3's protocol; a drive's
  # reference, its standing trial), cycle_start (the cycle's first posture), upright (every
  # angle zero, Appendix C's) or mean (the cycle's mean posture). Trunkdyn choice with
  # reserves at every disc (muscle_forces.reserves): docs/decisions.md, 'One rest posture
  # for every subject'
  rest_posture: standing
  project_oblique_force: false # scale oblique PCSAs by their sagittal fraction (trunkdyn option)
  # oblique aponeurosis points: straight (rib cage or iliac crest to the linea alba's end on
  # the other body, riding on both; trunkdyn fix) or myotorso (fixed on one body: EO1 and
  # IO1 turn into extensors in flexion)
  abdominal_wall: straight
  # Maximal force of chosen muscle groups scaled by a factor: the fatigued trunk of notebook
  # 06b (trunkdyn.model.fatigue).
  strength:
    # muscle groups whose maximal force is scaled: the extensors of Ch. 3's fatigue protocol
    # (ES = longissimus LTpT and iliocostalis ILpT pars thoracis; LTpL, ILpL pars lumborum;
    # MF multifidus; trunkdyn.model.muscles.GROUPS)
    groups: [ES, LTpL, ILpL, MF]
    # dimensionless, in (0, 1]: 1 is the unfatigued model of Ch. 6 (the default, so that
    # muscle_forces keeps the dissertation's results); fatigued_factor and recovered_factor
    # are Ch. 3's measurements
    factor: 1.0
    # extensor strength after the fatigue protocol, fraction of unfatigued (Ch. 3: 64.24 +-
    # 3.92 %); the spine-stability stages' matrix entry
    fatigued_factor: 0.6424
    # extensor strength after recovery, fraction of unfatigued (Ch. 3: 75.01 %); the spine-
    # stability stages' matrix entry
    recovered_factor: 0.7501
  # N*m/rad, smallest eigenvalue of the condensed rotational stiffness
  # (trunkdyn.model.stiffness; Cholewicki & McGill 1996) that the stability-constrained
  # recruitment keeps at every step; 0: stable (at least neutrally)
  stability_margin: 0.0
  # add head-neck and both arms to the thorax (trunkdyn option beyond the dissertation):
  # masses 6.94 % and 2 x 4.94 % of body mass, head CoM 50.02 % of its length below the
  # vertex (de Leva 1996, males), arms as point masses at the shoulders
  # (trunkdyn.model.anthropometry.with_head_arms); a drive with their centres of mass moves
  # them instead (trunkdyn.optimize.assembly.prescribed_head_arms)
  head_arms: false
  # posterior ligaments at every level (linear tension-only springs, Pintar et al. 1992
  # stiffnesses) and the muscles' passive force-length (Thelen 2003) as generalised forces
  # (trunkdyn option beyond the dissertation; trunkdyn.model.passive)
  passive_tissues: false
  # with passive_tissues: the posterior ligaments too (true) or only the muscles' passive
  # force-length (false)
  passive_ligaments: true
  # deg, incline of the S1 end plate in which S1 compression and shear are reported: the
  # L5-S1 disc frame of eq. 5.5 turned by it (0: the dissertation's horizontal S1; trunkdyn
  # option; 41 deg: mean sacral slope of 300 adults, Vialle et al. 2005)
  sacral_slope_deg: 0.0

# Muscle activations minimising metabolic power (eq. 5.18) subject to the equations of
# motion (Pyomo + Ipopt; trunkdyn.optimize).
muscle_forces:
  scheme: simultaneous     # simultaneous | per-step (the dissertation's)
  n_steps: 60              # time steps per 2-s cycle (Appendix B)
  # steps each per-step solve looks ahead (receding horizon; 1 is Appendix B's scheme, each
  # step alone). Default 8, trunkdyn choice: each step alone, linked by Newmark's rule under
  # the rate bounds below, is infeasible within a few steps, and shorter windows fail too
  # (docs/decisions.md, 'Per-step look-ahead'). A step whose window fails is retried with
  # the look-ahead doubled (up to 16).
  look_ahead_steps: 8
  # Coefficients of the metabolic power of eq. 5.18 (Anderson & Pandy 1999).
  cost:
    sin_coefficient_W_kg: 37.0 # W/kg, eq. 5.18 (Appendix B's code has 74/4 = 18.5)
    cos_coefficient_W_kg: 55.5 # W/kg, eq. 5.18 (Appendix B: 111/2)
  # Bounds per body (thorax, L1..L5): Appendix B's LB/UB (indices 46-81 of its unknown
  # vector; the physiological ranges of Sun et al. 2004), mm-based units.
  bounds:
    y_mm_lower: [-2.0, -3.3, -3.8, -2.9, -1.4, -0.6]
    y_mm_upper: [6.0, 6.0, 6.0, 6.0, 6.0, 6.0]
    vy_mm_s_lower: [-9.0, -9.0, -9.0, -9.0, -9.0, -9.0]
    vy_mm_s_upper: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
    ay_mm_s2_lower: [-700.0, -700.0, -700.0, -700.0, -700.0, -700.0]
    ay_mm_s2_upper: [700.0, 700.0, 700.0, 700.0, 700.0, 700.0]
    z_mm_lower: [5.0, 6.0, 7.0, 6.5, 7.0, 5.5]
    z_mm_upper: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
    vz_mm_s_lower: [-5.0, -5.0, -5.0, -5.0, -5.0, -5.0]
    vz_mm_s_upper: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
    az_mm_s2_lower: [-100.0, -100.0, -100.0, -100.0, -100.0, -100.0]
    az_mm_s2_upper: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
  # appendix_b: the bounds above (Appendix B); relaxed (default, trunkdyn choice):
  # trunkdyn.config.RELAXED_BOUNDS (5x every range, z >= 1 mm). Appendix B's z >= 5.5 mm at
  # L5-S1 caps its axial force at 200 N/mm x (10.23 - 5.5) mm = 946 N and |vz| <= 5 mm/s its
  # rate at 1000 N/s, less than the corrected model's cycles need (docs/decisions.md,
  # 'Relaxed bounds')
  bound_set: relaxed
  ipopt_tol: 1.0e-08       # Ipopt convergence tolerance (Ipopt's default)
  # Ipopt's iteration limit of a cycle (Ipopt's default; the study's cycles take 40-300
  # iterations, the anatomical profile's subject 3 about 850: docs/decisions.md, 'The
  # anatomical profile')
  max_iter: 3000
  # a reserve torque at each disc (OpenSim's reserve actuators), heavily weighted, so that
  # every cycle solves and says how much the muscles lack (reserve_share_peak); false: the
  # muscles alone. Trunkdyn choice: docs/decisions.md, 'One rest posture for every subject'
  reserves: true
  # N*m, the reserves' optimal torque: a reserve torque tau costs as the most expensive
  # fascicle at full activation (eq. 5.18) times (tau / reserve_torque_N_m)^2 (OpenSim's
  # optimal force of a reserve actuator). 0.1, trunkdyn choice, measured: the metabolic
  # power of the cycles that solve without reserves moves by at most 5e-4 (at 1 N*m by up to
  # 3.6 %), subject 2's is within 0.12 % of its limit: docs/decisions.md, 'One rest posture
  # for every subject'
  reserve_torque_N_m: 0.1
  # W s^6/m^2, weight of the translational jerk in the objective: w (da/dt)^2 per body,
  # direction and step, added to eq. 5.18's metabolic power, so the translations'
  # accelerations follow the movement instead of alternating from step to step (the 33-ms
  # steps cannot resolve the stiff translational modes, and the average-acceleration rule
  # leaves a step-to-step alternation free); 0: no penalty. Trunkdyn choice, measured:
  # docs/decisions.md, 'Smooth translations'; the anatomical profile uses
  # model.anatomical.jerk_weight. The reported objective is the metabolic power alone
  jerk_weight: 0.1

# Delayed reflex feedback about each solved cycle and its Floquet multipliers (the model's
# own dynamic stability, notebook 06b; trunkdyn.model.reflex, trunkdyn.stability.floquet).
reflex:
  # s, the reflex loop's delay for the fresh trunk: paraspinal reflex latency after sudden
  # trunk flexion, 60 ms in males (Miller et al. 2010, Clin Biomech 25: 541; 63-69 ms in
  # Radebold et al. 2000, 2001 and Granata et al. 2005 as cited there); electromechanical
  # delay not included
  latency_s: 0.06
  # s, loop delays at which every cycle's multipliers are computed: 0-120 ms, over the
  # monosynaptic (30-50 ms) and polysynaptic (50-80 ms) stretch-reflex latencies (Miller et
  # al. 2010, after Matthews 1991) and beyond, since fatigue lengthens the myoelectric and
  # electromechanical delay (Ch. 3 Introduction; Hagbarth et al. 1995, Hortobagyi et al.
  # 1991)
  delays_s: [0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12]
  # reflex over intrinsic stiffness of every muscle, dimensionless: reflexes supply 42 % of
  # the total stabilising trunk stiffness (Moorhouse & Granata 2007, J Biomech 40: 1058),
  # 0.42/0.58
  stiffness_ratio: 0.7241
  # semi-discretisation steps per cycle step (3.3 ms at 60 steps over 2 s; every delay must
  # be a whole number of them; trunkdyn choice: subject 1's largest exponent at 60 and 100
  # ms changes by < 0.1 % from 10 to 40; the cycle's own 33-ms step limits it more,
  # tools/floquet_resolution.py)
  sub_steps: 10

# The model of a measured movement on its moving pelvis (muscle-forces --recording, --drive
# or --recordings; the lift of notebook 08): these fields replace the study's where the
# command line sets nothing else (Config.for_recordings).
recordings:
  # model.profile of a measured movement: anatomical (trunkdyn choice: a measured body has
  # head, arms and passive tissues, and with the dissertation's 200 N/mm axial disc spring
  # the translation bounds cap the L5-S1 compression at 1.84 kN, docs/decisions.md, 'A real
  # lift')
  profile: anatomical
  # Pa, maximal muscle stress in place of model.hill.stress_Pa: 100 N/cm^2, that of the
  # thoracolumbar model of Bruno, Bouxsein & Anderson 2015 (J Biomech Eng 137: 081003),
  # within the 40-130 N/cm^2 fitted to older adults' extension strength (Burkhart et al.
  # 2018, J Orthop Res 36: 498); at eq. 5.10's 46 N/cm^2 the extensors saturate in the 15-kg
  # stoop lift and reserves carry a third of its L5/S1 moment (docs/decisions.md, 'A real
  # lift')
  stress_Pa: 1000000.0
  # deg, in place of model.anatomical.sacral_slope_deg: 0, S1 loads in the model's L5-S1
  # disc frame (eq. 5.5), the frame of the lifting studies they are compared with; the
  # model's lumbar column is straight, so the anatomical sacral slope's frame would count
  # about sin 41 deg = 0.66 of the compression as shear (trunkdyn choice)
  sacral_slope_deg: 0.0
  # time steps over a measured movement in place of muscle_forces.n_steps (trunkdyn choice:
  # the 3.6-s lift at 20 steps gives a peak L5/S1 moment 3.8 % below that at 60 steps in a
  # tenth of the time, benchmarks/README.md)
  n_steps: 20

# The shared stoop lift of notebook 08 (Millard, Sreenivasa & Mombaur 2017, Front Robot AI
# 4: 41; MIT licence; data/realdata/README.md): the arguments of its stages' commands in
# dvc.yaml (trunkdyn cycle, top-down and muscle-forces).
lift:
  recording: data/realdata/stoop_lift_15kg.c3d # the lift (.c3d, Plug-in Gait markers)
  # the subject's quiet standing (the drive's reference posture, at which the disc springs
  # are unloaded)
  standing: data/realdata/stoop_neutral_standing.c3d
  # kg, the subject's body mass (Millard et al. 2017's subject model 81.68 kg; 801 N on the
  # force plates standing)
  mass_kg: 81.7
  height_m: 1.73           # m, the subject's stature (Millard et al. 2017)
  sex: male                # the subject's (Millard et al. 2017)
  load_kg: 15.0            # kg, the box (Millard et al. 2017)
  # s on the recording's clock, when the hands take the box: the box's force plate starts to
  # unload at 2.14 s (Millard et al. 2017's repository,
  # stoop1_t169_f620f800_F1Cop1F2Cop2.csv)
  load_from_s: 2.14

# Where per-trial work runs (trunkdyn.runtime.parallel); results are identical either way.
compute:
  # null: locally (a local cluster of compute.workers); else a running Dask scheduler, e.g.
  # tcp://host:8786 (the environment variable TRUNKDYN_SCHEDULER overrides)
  scheduler_address: null
  workers: 2               # worker processes of the local Dask cluster (1 thread each); 0 or 1: in-process
