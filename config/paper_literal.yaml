# The paper's setting taken literally: servo/flapping lag tau_f = 0.1 s, the step switch
# of the reference at t = 7 s. Every controller diverges shortly after the switch; see
# docs/REPRODUCTION.md for the analysis.
/**:
  ros__parameters:
    seed: 0
    duration: 30.0
    control_period: 0.005
plant:
  ros__parameters:
    servo_lag: 0.1
