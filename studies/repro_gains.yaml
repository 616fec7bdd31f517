# REPRODUCTION.md, held-out protocol and statistics/effort table (issue 11, points 1 and 4):
# the three laws at today's observer gains and at the paper's, on the tuning seeds
# (0-99, on which L_force = 1 was chosen) and on held-out seeds (100-599, never used for tuning).
#   study studies/repro_gains.yaml --jobs 1 --out studies/out/repro_gains
name: repro_gains
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  tuning: "0:100"
  heldout: "100:600"
sweep:
  points:
    - {observer.L_force: 1.0, observer.L_moment: [10.0, 10.0, 20.0]}    # today's default
    - {observer.L_force: 10.0, observer.L_moment: [10.0, 10.0, 20.0]}   # paper's L_force
    - {observer.L_force: 10.0, observer.L_moment: [1.0, 1.0, 20.0]}     # paper-equivalent L_force and L_moment
metrics:
  settling_band: 0.1
  chatter_cutoff: 10.0
statistics:
  bootstrap_resamples: 2000
  bootstrap_seed: 20190101
  confidence: 0.95
  ordering_metric: mean_abs
  compare: [x_mean_abs, y_mean_abs, z_mean_abs, norm_itae, norm_mean_abs,
            longitudinal_effort, lateral_effort, collective_effort,
            longitudinal_tv_rate, lateral_tv_rate, lateral_hf_share]
  primary: norm_itae
