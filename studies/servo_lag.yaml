# 1-D sweep: how the servo/flapping lag tau_f erodes the comparison (the Routh limit of the
# linearised position chain is 0.045 s, docs/REPRODUCTION.md). Tuning and held-out seed sets.
#   study studies/servo_lag.yaml --jobs 2                       (2 x 4 x 100 x 3 = 2400 runs, 30 s each)
#   study studies/servo_lag.yaml --scheduler tcp://HOST:8786    (on a Dask cluster)
name: servo_lag
base: ../config/scenario.yaml          # relative to this file
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  tuning: "0:100"
  heldout: "100:200"
sweep:
  grid:
    plant.servo_lag: [0.0, 0.01, 0.02, 0.04]
metrics:
  settling_band: 0.1                   # m
  chatter_cutoff: 10.0                 # Hz
statistics:
  bootstrap_resamples: 2000
  bootstrap_seed: 20190101
  confidence: 0.95
  ordering_metric: mean_abs
  compare: [x_mean_abs, y_mean_abs, z_mean_abs, norm_itae, lateral_tv_rate]
  primary: norm_itae
