# REPRODUCTION.md, "What drives the ordering" (third-edition issue, A6): the review's figures,
# re-measured. Four laws (BS+DO is BS with the same HOSMDO feed-forward as FT+DO) on 200
# held-out seeds, at today's configuration, with neither uncertainty nor wind, and with BS's
# first gain raised from the paper's k_1 = 2 to 3 (k_1 only: FT's beta is a separate parameter).
# The time-window split of FT/BS is `python tools/repro_review.py windows`.
#   study studies/repro_ordering.yaml --jobs 1 --out studies/out/repro_ordering
name: repro_ordering
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do, ft, bs, bs_do]
seeds:
  heldout: "100:300"
sweep:
  points:
    - {plant.uncertainty: 0.5}                                # today's default (config/scenario.yaml's value)
    - {plant.uncertainty: 0.0, plant.wind.enabled: false}     # no uncertainty, no wind
    - {controller.k: [3.0, 5.0, 20.0, 50.0]}                  # BS with k_1 = 3
statistics:
  ordering_metric: mean_abs
  compare: [x_mean_abs, y_mean_abs, z_mean_abs, norm_itae, norm_mean_abs]
  primary: norm_itae
