# Robot settings for swarms of several hundred robots and more, over the defaults of robot.yaml:
#   scripts/swarm run --robots 1000 --robots-per-process 50 --params-file ros2_ws/params/large_swarm.yaml
# With the defaults a swarm of 1 000 nucleates grains all over its middle (a fluid robot's
# neighbours pass for still after ~32 steps of consistent readings) and ends a polycrystal
# (within d_u +-5% ~0.65, 9-16 holes). Judging stillness strictly and letting robots nucleate
# alone only late grows one crystal from the wall instead (docs/algorithm_default_law.md,
# "A thousand robots, run to the end"). At 100 robots it is no better than the defaults.
/**:
  ros__parameters:
    lattice:
      still_motion: 0.002      # d_u/step: a neighbour's filter must allow less motion than this to count as still
      nucleation_steps: 3000   # steps with no border and < 2 still robots in view before a robot anchors alone
