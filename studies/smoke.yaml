# A 2 x 2 sweep x 5 seeds x 3 controllers, 8 s of flight (past the t = 7 s switch): about a minute.
#   study studies/smoke.yaml --out /tmp/smoke
name: smoke
base: ../config/scenario.yaml
duration: 8.0
controllers: [ft_do, ft, bs]
seeds:
  tuning: "0:5"
sweep:
  grid:
    plant.servo_lag: [0.005, 0.01]
    observer.L_force: [1.0, 3.0]        # a scalar fills all three axes
