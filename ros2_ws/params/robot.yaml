# Defaults of every robot node (swarm_robot robot_node). `scripts/swarm run` copies these into
# the run folder and sets what the scenario fixes (spacing, sensing radius and noise, speed
# limits) and what its flags ask (law, filtered). Lengths in metres, or in d_u where it says so.
/**:
  ros__parameters:
    spacing: 1.0            # d_u, m (from the scenario)
    sensing_radius: 2.5     # SB, m (from the scenario)
    range_noise: 0.10       # sensor model: range sigma, fraction of the range
    bearing_noise: 0.02     # sensor model: bearing sigma, rad
    max_speed: 0.5          # m/s
    max_turn_rate: 2.0      # rad/s
    law: lattice            # lattice (default) or paper
    filtered: true          # Kalman filter on (false: raw readings)
    adaptive_filter: true   # process noise adapts: the filter sharpens while the swarm is still
    gain: 1.0               # 1/s
    turn_gain: 3.0          # 1/s
    dead_band: 0.002        # d_u
    safety_distance: 0.4    # d_u
    seed: 0                 # set per robot by the orchestrator
    watchdog_timeout: 0.8   # wall s without readings before the robot stops itself; 0: off
