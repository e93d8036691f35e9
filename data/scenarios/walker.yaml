# A walker (0.3 m disc, 0.5 m/s) crossing the default route 20 m from the start, from
# its left to its right, out of the route's way before a robot at 6.0 m/s could get there.
# Written by wmr_sim.scenario_gen thesis-examples.
obstacles:
- radius: 0.3
  path:
  - [0.0, 17.349329884179177, 12.408341029921903]
  - [6.666666666666666, 19.483277883060776, 9.847603431263984]
