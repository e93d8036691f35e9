# A walker (0.3 m disc, 0.5 m/s) crossing the default route 20 m from the start, from
# its left to its right, out of the route's way before a robot at 6.0 m/s could get there.
# Written by wmr_sim.scenario_gen thesis-examples.
obstacles:
- radius: 0.3
  path:
  - [0.0, 17.5647692992091, 12.036173820000135]
  - [6.666666666666666, 19.92179190316426, 9.679151216044975]
