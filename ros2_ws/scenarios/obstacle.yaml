# Paper Fig. 8: the curved surface of Fig. 7 with a circular obstacle inside the area the swarm
# covers. Format: docs/scenarios.md.
name: obstacle
description: 100 robots over a curved wall around a circular obstacle (paper Fig. 8)
robots: 100
seed: 3
spacing: 1.0
free_space:
  exterior:
    - arc: {center: [0.0, 14.0], radius: 14.0, from_deg: 200.0, to_deg: 340.0}
    - [13.16, 25.0]
    - [-13.16, 25.0]
  obstacles:
    - circle: {center: [0.0, 3.6], radius: 1.0}
placement:
  region: {rect: [-13.0, 0.0, 13.0, 25.0]}
  origin: [0.0, 0.0]
  density: 1.0
  min_separation: 0.5
entry: {rect: [-3.0, 0.0, 3.0, 25.0]}   # new robots: where this is 1.2-2 d_u from the swarm
sensing: {radius: 2.5, range_noise: 0.10, bearing_noise: 0.02}
robot: {radius: 0.1, max_speed: 0.5, max_turn_rate: 2.0}
time: {dt: 0.1, max_time: 400.0}
