# The four helicopter actuator commands (servo inputs before the flapping lag).

std_msgs/Header header          # stamp: time t_k of the state this command answers; frame_id: "body"
float64 collective              # delta_col, main rotor collective [rad]
float64 longitudinal            # delta_lon, longitudinal cyclic [rad]
float64 lateral                 # delta_lat, lateral cyclic [rad]
float64 pedal                   # delta_ped, tail rotor pedal [rad]
