name: payload_pickup
description: hover in today's wind; at t = 5 s a 20 % payload is picked up (the vehicle's mass and inertia x 1.2, on any airframe); the laws keep the nominal mass
duration: 20.0
reference: {kind: hover}
faults: {payload_time: 5.0, payload_scale: 1.2}
