# trunkdyn study parameters. Defaults are the dissertation's choices; each line says its
# unit and source. DVC tracks these sections, so changing one value reruns only the
# stages that depend on it. Remove a key to fall back to the library default.

cohort:
  # Ch. 3: ten subjects (five men, five women). Names S01..S10 (SYNTHETIC cohort).
  subjects: [S01, S02, S03, S04, S05, S06, S07, S08, S09, S10]
  # fatigue x task (asymmetry) x pelvis (lower-limb constraint); 2 replicates each (Ch. 3).
  conditions:
    - before_symmetric_constrained
    - before_symmetric_free
    - before_asymmetric_constrained
    - before_asymmetric_free
    - after_symmetric_constrained
    - after_symmetric_free
    - after_asymmetric_constrained
    - after_asymmetric_free

preprocess:
  cutoff_hz: 10.0        # Hz, low-pass cut-off (Ch. 3: 10 Hz Butterworth)
  order: 2               # filter order (Ch. 3: 2nd order; Appendix B butter(2, fc/fn))
  drop_first: 5          # cycles removed at the start (Ch. 3)
  keep: 20               # cycles analysed (Ch. 3: "6000 data points per 20 movement cycles")
  drop_last: 5           # cycles removed at the end (Ch. 3)
  resample: 6000         # samples of the 20 kept cycles (Ch. 3, Appendix B)
  angles: relative       # relative (T10 in S1 frame) | appendix_b (difference of Euler angles)

stability:
  dt_s: 0.006666666666666667   # s per resampled sample (Appendix B: time = sample/150)
  dim: 6                 # embedding dimension n (Ch. 3: n = 6)
  delay_samples: 30      # samples, Td = 200 ms at 1/150 s (Ch. 3)
  theiler_samples: null  # samples; null = mean period of the series (Rosenstein et al. 1993)
  horizon_s: 4.0         # s, length of the divergence curve (Appendix B plots 0-4)
  fit_s: [0.0, 1.5]      # s, least-squares fit window (Appendix B: time <= 1.5)
  cycle_period_s: 2.0    # s, for lambda per cycle (Ch. 3: 30 cycles per minute)
  fnn_max_dim: 10        # largest dimension examined by false nearest neighbours
  fnn_rtol: 15.0         # FNN criterion 1 threshold (Kennel et al. 1992)
  fnn_atol: 2.0          # FNN criterion 2 threshold (Kennel et al. 1992)
  fnn_threshold: 0.01    # fraction of false neighbours counted as zero (trunkdyn choice)
  ami_bins: 16           # histogram partitions of the AMI estimate (TISEAN default)
  ami_smooth: 9          # lags of the moving average before the AMI minimum (trunkdyn choice)

synth:
  # SYNTHETIC cohort model (lib/trunkdyn/synth/cohort.py documents every term).
  seed: 20080901
  duration_s: 60.0       # s per trial (Ch. 3: one minute)
  fs_hz: 100.0           # Hz (Ch. 3)
  lambda_base: 0.87      # 1/s, local divergence rate before fatigue (Ch. 3 mean)
  lambda_subject_cv: 0.1 # between-subject SD of ln(lambda)
  fatigue_effect: 0.6    # relative increase of the local divergence rate when fatigued
  task_effect: 0.0       # relative change for asymmetric trials (none built in)
  pelvis_effect: 0.0     # relative change for free-pelvis trials (none built in)
  contraction_per_s: 10.0  # 1/s, contraction at the upright contact (sphere, Ch. 3)
  contact_width: 0.6     # rad, width of the contact phase
  deviation_deg: [6.0, 3.0, 3.0]  # deg, variability entering flexion, bend, twist
  flexion_deg: 60.0      # deg (Ch. 3: target at 60 degrees of trunk flexion)
  flexion_sd_deg: 5.0    # deg, between subjects
  period_range_s: [1.86, 1.92]  # s, pace slightly ahead of the 2-s metronome
  amp_cv: 0.0            # cycle-to-cycle amplitude variation
  phase_sd: 0.05         # rad, metronome-tracking phase error
  phase_tau: 2.0         # s, its correlation time
  asym_bend_deg: 8.0     # deg, lateral bend of the one-handed reach
  asym_twist_deg: 15.0   # deg, axial twist of the one-handed reach
  sym_bend_deg: 1.0
  sym_twist_deg: 1.0
  pelvis_free_deg: 25.0  # deg, pelvic flexion free standing
  pelvis_fixed_deg: 3.0  # deg, pelvic flexion when strapped
  noise_deg: 0.1         # deg, sensor orientation noise per axis
