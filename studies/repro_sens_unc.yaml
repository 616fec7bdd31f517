# REPRODUCTION.md, sensitivity (issue 11, point 3): one-at-a-time 1-D sweep of plant.uncertainty,
# everything else at the default (config/scenario.yaml), on 100 held-out seeds (never used for tuning).
#   study studies/repro_sens_unc.yaml --jobs 1 --out studies/out/repro_sens_unc
name: repro_sens_unc
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  heldout: "100:200"
sweep:
  grid:
    plant.uncertainty: [0.0, 0.33, 0.67, 1.0]
statistics:
  ordering_metric: mean_abs
  compare: [norm_itae, norm_mean_abs]
  primary: norm_itae
