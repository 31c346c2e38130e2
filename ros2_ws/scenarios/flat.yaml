# Paper Fig. 6: robots spread over a flat surface. The wall is the bottom edge (y = 0) of a room
# much larger than the swarm, so only that wall shapes it. Format: docs/scenarios.md.
name: flat
description: 100 robots spread from a random patch over a flat wall (paper Fig. 6)
robots: 100
seed: 1
spacing: 1.0                    # d_u, metres
free_space:
  exterior: {rect: [-25.0, 0.0, 25.0, 25.0]}
placement:                      # an arbitrary, distinct, seeded spread against the wall
  region: {rect: [-25.0, 0.3, 25.0, 25.0]}
  origin: [0.0, 0.0]            # the spread fills the part of the region nearest this point
  density: 1.0                  # robots per m^2 (a triangle lattice of d_u = 1 m holds 1.155)
  min_separation: 0.5           # metres
entry: {rect: [-3.0, 0.0, 3.0, 25.0]}   # new robots: where this is 1.2-2 d_u from the swarm
sensing:
  radius: 2.5                   # SB, metres
  range_noise: 0.10             # sigma, fraction of the range (the paper's sonar)
  bearing_noise: 0.02           # sigma, radians
robot:
  radius: 0.1                   # disc, metres
  max_speed: 0.5                # m/s
  max_turn_rate: 2.0            # rad/s
time:
  dt: 0.1                       # s
  max_time: 300.0               # s of sim time at most
