# A blocker that appears on the default route (thesis map, 5 obstacles, seed 1;
# route (1, 1) -> (20, 20)): a 1 m disc 10 m along the first leg, appearing at
# t = 0.833 s, when a robot driving at 6.0 m/s from the start is still >= 4 m away.
# Written by wmr_sim.scenario_gen thesis-examples.
obstacles:
- radius: 1.0
  appear: 0.8333333333333334
  path:
  - [0.0, 9.468900754871173, 6.317679945628777]
