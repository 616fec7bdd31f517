# 2-D sweep: servo lag x force-channel observer gain L_force (a scalar fills the three axes).
# Heatmaps of ordering frequency, divergence rate and median paired ratio per seed set.
#   study studies/lag_vs_observer_gain.yaml --jobs 2            (3 x 3 x 50 x 3 = 1350 runs)
name: lag_vs_observer_gain
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  tuning: "0:50"
sweep:
  grid:
    plant.servo_lag: [0.005, 0.01, 0.02]
    observer.L_force: [1.0, 3.0, 10.0]
statistics:
  primary: norm_itae
