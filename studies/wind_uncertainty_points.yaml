# A list of points (no grid): wind noise and model uncertainty, vector parameters as vectors.
name: wind_uncertainty_points
base: ../config/scenario.yaml
duration: 30.0
seeds:
  tuning: "0:20"
  heldout: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109]
sweep:
  points:
    - {plant.wind.sigma: 3.6576, plant.uncertainty: 0.5}
    - {plant.wind.sigma: 7.0, plant.uncertainty: 0.5}
    - {plant.wind.sigma: 3.6576, plant.uncertainty: 1.0, plant.wind.mean: [8.0, 2.0]}
    - {controller.beta: [3.0, 6.0, 25.0, 60.0], controller.k: [3.0, 6.0, 25.0, 60.0]}
