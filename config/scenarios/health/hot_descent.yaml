# A long descent (1.1 km, the grade falling from 25 %, gravel) in 65 deg C air with brakes warm
# from the way up: the brakes hold the speed, and the health monitor slows the vehicle before
# they overheat (less speed, less brake power; docs/HEALTH.md).
name: hot_descent
seed: 4
duration_s: 900
world:
  size_m: [2000, 200]
  ambient_c: 65
  terrain: {default: gravel}
  hills: [{x: -400, y: 100, height_m: 380, radius_m: 2400}]
start: {x: 800, y: 100, yaw_deg: 0}
thermal:
  initial_c: {brake_l: 230, brake_r: 230}
mission:
  behavior: waypoints
  waypoints: [[1000, 100], [1300, 100], [1600, 100], [1900, 100]]
  speed_mps: 5.0
  goal_tolerance_m: 3.0
