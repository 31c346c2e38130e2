# Defaults of the world node (swarm_world world_node). `scripts/swarm run` sets the scenario,
# robot count, seed, time limit, sensor noise and bag path from its flags. Wall seconds unless
# it says sim.
world:
  ros__parameters:
    scenario_file: ""           # path of a scenario YAML (ros2_ws/scenarios/*.yaml)
    robots: 0                   # 0: the scenario's count
    seed: -1                    # -1: the scenario's seed
    max_time: 0.0               # sim s; 0: the scenario's
    range_noise: -1.0           # range sigma / range; -1: the scenario's
    bearing_noise: -1.0         # bearing sigma, rad; -1: the scenario's
    lockstep: true              # wait for every robot each step (false: free-running)
    step_deadline: 2.0          # s
    join_deadline: 30.0         # s to wait for a robot's first answer
    resend_period: 1.0          # s of silence before a step's readings are sent again
    failure_timeout: 5.0        # s of silence after a deadline: the robot has failed
    realtime_factor: 1.0        # free-running only: sim s per wall s
    bag_path: ""                # empty: no recording
    record_detections: true     # record detections, border, reports of every robot
    status_period: 0.5          # s between /diagnostics
    markers_every: 10           # steps between /swarm/markers
    metrics_every: 10           # steps between metric updates
    stop_when_converged: true
    converged_share: 0.95       # within d_u +-5% share that counts as converged
    converged_holes: 0          # ... with at most this many holes (-1: any)
    settle_time: 10.0           # sim s converged and still before the run ends
    still_distance: 0.05        # d_u: a robot that moved less since the last metric update is still
    still_share: 0.95           # the swarm is still when this share of its robots is; 1: all
    keep_failed_bodies: false   # failed robots stay as obstacles
    quiet_start_cores: 0.5      # first step waits for the host below this many busy cores; 0: no wait
    quiet_start_timeout: 30.0   # s: at most this long
