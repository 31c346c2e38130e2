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
    watchdog_timeout: 0.8   # wall s without readings before the robot stops itself (or 3x the longest recent gap between readings, if longer); 0: off
    # The default law's settings (core/lattice_law.py, LatticeParams: what each one means);
    # lengths in d_u, angles in rad. Its spacing and sensing radius are the two above.
    lattice:
      bond_tolerance: 0.25          # two robots d_u (1 +- this) apart are a bond of the fit
      fit_scale: 2.5                # Gaussian length of the fit's weights
      border_weight: 1.0            # a border's pull on the fit, against all bonds seen
      border_align: 0.2617993877991494  # 15 deg: a border this near a lattice direction sets it
      front_snap: 1.3               # a first-row robot this near a border takes its line
      site_clearance: 0.5           # a site nearer the border than this is the border's
      occupied_radius: 0.45         # a robot this near a site occupies it
      move_gain: 2                  # surface tension: move for this many more neighbours
      reach: 2.1                    # sites this near are candidates for a voluntary move
      claim_probability: 0.25       # per step, to start a surface-tension move
      migrate_probability: 0.05     # per step, to step into an enclosed vacancy
      migrate_cluster: 4            # largest enclosed hole (sites) that migration fills
      unseen_unknown: true          # a hole whose far rim is out of view may be enclosed (for a robot held all round but for it)
      surface_drift: true           # robots in <= 2 triangles slide toward where more robots are
      claim_steps: 200              # a committed move not done in this many steps is dropped
      reached: 0.15                 # a committed site this near is reached
      rest_sigmas: 4.0              # start moving beyond this many sigmas of the target ...
      rest_floor: 0.004             # ... but at least this far
      rest_cap: 0.025               # ... and at most this far
      stop_sigmas: 1.0              # stop within this many sigmas ...
      stop_floor: 0.002             # ... at least
      stop_cap: 0.008               # ... at most
      growth: true                  # grow one crystal from the borders: fluid until anchored
      still_motion: 0.005           # d_u/step: a neighbour filtered as moving less is still
      fluid_jitter: 0.2             # d_u: a fluid robot's random drift
      nucleation_steps: 300         # steps with no border and < 2 still robots in view: anchor anyway
      wall_points: true             # border sites give virtual points p_v (false: they only bound)
      bend_turn: 0.0                # rad per d_u of own motion along a border: one turning faster is a bend (0: none; 0.15 trips obstacles of radius ~d_u only)
      bend_weight: 0.1              # a bend's pull on the fit, against a straight border's
      border_springs: 0.0           # d_u: nearer a border, springs to the neighbours instead of a site (0: off)
      bond_routes: false            # a committed move blocked by a neighbour goes through the middle of a bond
      route_clearance: 0.45         # d_u: what a bond route keeps from the neighbours (> safety_distance)
      crowd_distance: 0.0           # d_u: a neighbour nearer than this sends the robot off its site (0: off)
    # The paper's law (core/paper_law.py, PaperParams).
    paper:
      equilateral_tolerance: 0.01   # a triangle within d_u (1 +- this) is E_i
      unit_range_tolerance: 0.05    # P_u: robots within d_u (1 + this)
      sweep_width: 0.5235987755982988   # 30 deg: half-width of the 60-degree sweep test
      energy_slack: 0.05            # repair abandoned when q_i rises this much
