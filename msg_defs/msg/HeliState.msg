# Helicopter rigid-body state at one simulation step.
# Frames: earth = NED (x north, y east, z down), body = FRD. Euler angles are ZYX:
# R = Rz(yaw) Ry(pitch) Rx(roll) maps body vectors to earth.

std_msgs/Header header          # stamp: simulated time t_k; frame_id: "ned"
uint64 step                     # lockstep step index k (t_k = k * control period)
float64[3] position             # P, earth NED [m]
float64[3] velocity             # V = dP/dt, earth NED [m/s]
float64[3] euler                # [roll phi, pitch theta, yaw psi], ZYX [rad]
float64[3] angular_velocity     # omega = [p, q, r], body FRD [rad/s]
float64[2] flapping             # servo/flapping states [lon, lat] of the plant (truth) [rad]
uint32 rejected_commands        # actuator commands rejected by the plant so far (NaN/Inf/range) [count]
uint32 late_commands            # real-time mode: steps whose command came late, last one held [count]
