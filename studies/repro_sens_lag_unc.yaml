# REPRODUCTION.md, sensitivity (issue 11, point 3): the one 2-D map, servo lag x uncertainty
# amplitude, 100 held-out seeds per cell; heatmaps of ordering share, divergence rate, paired ratio.
#   study studies/repro_sens_lag_unc.yaml --jobs 1 --out studies/out/repro_sens_lag_unc
name: repro_sens_lag_unc
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  heldout: "100:200"
sweep:
  grid:
    plant.servo_lag: [0.005, 0.01, 0.02, 0.03]
    plant.uncertainty: [0.0, 0.33, 0.67, 1.0]
statistics:
  ordering_metric: mean_abs
  compare: [norm_itae, norm_mean_abs]
  primary: norm_itae
