# Desired trajectory at one time, with the analytic derivatives the controller needs.
# Earth frame NED.

std_msgs/Header header          # stamp: simulated time the reference is evaluated at; frame_id: "ned"
float64[3] position             # P_d, earth NED [m]
float64[3] velocity             # dP_d/dt, earth NED [m/s]
float64[3] acceleration         # d2P_d/dt2, earth NED [m/s^2]
float64[3] jerk                 # d3P_d/dt3, earth NED [m/s^3]
float64[3] snap                 # d4P_d/dt4, earth NED [m/s^4]
float64 yaw                     # psi_d [rad]
float64 yaw_rate                # dpsi_d/dt [rad/s]
float64 yaw_acceleration        # d2psi_d/dt2 [rad/s^2]
