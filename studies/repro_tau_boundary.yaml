# REPRODUCTION.md, stability (issue 11, point 2): the empirical divergence boundary in the
# servo/flapping lag tau_f, over 100 held-out seeds, with the paper's step at 7 s and with the
# switch smoothed over 2 s (which removes the large-signal transient and leaves the small-signal limit).
#   study studies/repro_tau_boundary.yaml --jobs 1 --out studies/out/repro_tau_boundary
name: repro_tau_boundary
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs]
seeds:
  heldout: "100:200"
sweep:
  grid:
    reference.smooth_switch: [0.0, 2.0]
    plant.servo_lag: [0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1]
statistics:
  compare: [norm_itae]
  primary: norm_itae
