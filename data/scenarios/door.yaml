# A door that opens: a wall of 0.6 m discs along y = 5.5 across the whole map (thesis
# map, 5 obstacles, seed 1), across the default route; the door (obstacles[0], a 1.2 m
# disc where the route crosses, 8.3 m from the start) vanishes at t = 5 s and leaves a
# 1.8 m gap, the only way through: the robot has to wait for it.
# Written by wmr_sim.scenario_gen thesis-examples.
obstacles:
- radius: 1.2
  vanish: 5.0
  path:
  - [0.0, 8.0, 5.5]
- radius: 0.6
  path:
  - [0.0, 0.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 1.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 2.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 3.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 4.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 5.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 6.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 9.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 10.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 11.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 12.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 13.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 14.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 15.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 16.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 17.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 18.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 19.5, 5.5]
- radius: 0.6
  path:
  - [0.0, 20.5, 5.5]
