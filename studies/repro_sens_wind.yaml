# REPRODUCTION.md, sensitivity (issue 11, point 3): one-at-a-time 1-D sweep of plant.wind.sigma,
# everything else at the default (config/scenario.yaml), on 100 held-out seeds (never used for tuning).
#   study studies/repro_sens_wind.yaml --jobs 1 --out studies/out/repro_sens_wind
name: repro_sens_wind
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  heldout: "100:200"
sweep:
  grid:
    plant.wind.sigma: [0.0, 3.6576, 7.3152, 10.9728]
statistics:
  ordering_metric: mean_abs
  compare: [norm_itae, norm_mean_abs]
  primary: norm_itae
