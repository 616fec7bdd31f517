# Lumped disturbances and their first two time derivatives.
# Published by the observer (estimate) and by the plant (ground truth, same type).
# Force channel in the earth frame NED, moment channel in the body frame FRD.

std_msgs/Header header          # stamp: simulated time t_k; frame_id: "ned"
float64[3] force                # Delta F, earth NED [m/s^2]
float64[3] force_rate           # d(Delta F)/dt, earth NED [m/s^3]
float64[3] force_accel          # d2(Delta F)/dt2, earth NED [m/s^4]
float64[3] moment               # Delta M, body FRD [rad/s^2] (servo-lag mismatch included)
float64[3] moment_rate          # d(Delta M)/dt, body FRD [rad/s^3]
float64[3] moment_accel         # d2(Delta M)/dt2, body FRD [rad/s^4]
float64[2] wind                 # wind d_w along body [x_b, y_b] (truth only; 0 in estimates) [m/s]
uint32 rejected_inputs          # input messages this publisher rejected (NaN/Inf/range) [count]
