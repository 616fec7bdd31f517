# REPRODUCTION.md, observer-gain sweep (issue 11, point 1): FT+DO over L_force with L_moment at
# today's (10, 10, 20) and at the paper-equivalent (1, 1, 20), tuning seeds 0-99 and held-out
# seeds 100-599. FT and BS do not read the estimates: their runs are in studies/repro_gains.yaml;
# tools/repro_figures.py joins the two for the paired ratios.
#   study studies/repro_L_sweep.yaml --jobs 1 --out studies/out/repro_L_sweep
name: repro_L_sweep
base: ../config/scenario.yaml
duration: 30.0
controllers: [ft_do]
seeds:
  tuning: "0:100"
  heldout: "100:600"
sweep:
  grid:
    observer.L_moment: [[10.0, 10.0, 20.0], [1.0, 1.0, 20.0]]
    observer.L_force: [0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0]
metrics:
  settling_band: 0.1
  chatter_cutoff: 10.0
statistics:
  primary: norm_itae
  compare: [norm_itae]
