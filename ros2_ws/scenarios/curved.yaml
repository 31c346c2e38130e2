# Paper Fig. 7: robots spread over a curved surface: a bowl (an arc of radius 14 m) whose bottom
# is at the origin. Format: docs/scenarios.md.
name: curved
description: 120 robots spread from a random patch over a curved wall (paper Fig. 7)
robots: 120
seed: 2
spacing: 1.0
free_space:
  exterior:
    - arc: {center: [0.0, 14.0], radius: 14.0, from_deg: 200.0, to_deg: 340.0}
    - [13.16, 25.0]
    - [-13.16, 25.0]
placement:
  region: {rect: [-13.0, 0.0, 13.0, 25.0]}
  origin: [0.0, 0.0]
  density: 1.0
  min_separation: 0.5
entry: {rect: [-3.0, 0.0, 3.0, 25.0]}   # new robots: where this is 1.2-2 d_u from the swarm
sensing: {radius: 2.5, range_noise: 0.10, bearing_noise: 0.02}
robot: {radius: 0.1, max_speed: 0.5, max_turn_rate: 2.0}
time: {dt: 0.1, max_time: 400.0}
