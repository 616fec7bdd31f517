# REPRODUCTION.md, "Limits of the protocol" (third-edition issue, A8): the directions the
# first sweeps left out, one at a time around today's configuration, on 100 held-out seeds:
# the mean wind d_c, the wind input matrix B_wind (scaled as a whole) and an
# input-multiplicative uncertainty (one channel's applied command scaled from t = 0, the
# loss-of-effectiveness fault; eq. 54 perturbs only the states).
#   study studies/repro_sens_more.yaml --jobs 1 --out studies/out/repro_sens_more
name: repro_sens_more
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  heldout: "100:200"
sweep:
  points:
    - {plant.wind.mean: [0.0, 0.0]}
    - {plant.wind.mean: [2.5, 2.5]}
    - {plant.wind.mean: [5.0, 5.0]}                  # today's
    - {plant.wind.mean: [10.0, 10.0]}
    - {model.B_wind: [0.05, 0.0, 0.0, 0.075, 0.0, 0.0, 0.0, 0.05, 0.05, 0.0, 0.0, 0.0]}   # B_wind x 0.5
    - {model.B_wind: [0.2, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.2, 0.2, 0.0, 0.0, 0.0]}        # B_wind x 2
    - {plant.fault.loe_time: 0.0, plant.fault.loe_channel: col, plant.fault.loe_effectiveness: 0.8}
    - {plant.fault.loe_time: 0.0, plant.fault.loe_channel: lon, plant.fault.loe_effectiveness: 0.8}
    - {plant.fault.loe_time: 0.0, plant.fault.loe_channel: lat, plant.fault.loe_effectiveness: 0.8}
    - {plant.fault.loe_time: 0.0, plant.fault.loe_channel: ped, plant.fault.loe_effectiveness: 0.8}
statistics:
  ordering_metric: mean_abs
  compare: [norm_itae, norm_mean_abs]
  primary: norm_itae
