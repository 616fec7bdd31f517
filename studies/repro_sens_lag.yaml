# REPRODUCTION.md, sensitivity (issue 11, point 3): one-at-a-time 1-D sweep of plant.servo_lag,
# everything else at the default (config/scenario.yaml), on 100 held-out seeds (never used for tuning).
#   study studies/repro_sens_lag.yaml --jobs 1 --out studies/out/repro_sens_lag
name: repro_sens_lag
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  heldout: "100:200"
sweep:
  grid:
    plant.servo_lag: [0.005, 0.01, 0.02, 0.03, 0.05, 0.1]
statistics:
  ordering_metric: mean_abs
  compare: [norm_itae, norm_mean_abs]
  primary: norm_itae
