# A long climb (1.9 km, the grade rising to 26 % and easing to the top, dry sand) in 65 deg C
# air, with a transmission already hot from work: the health monitor derates the speed as the oil
# nears its limit, and lifts it again as the oil cools on the easier grade (docs/HEALTH.md).
name: hot_climb
seed: 3
duration_s: 900
world:
  size_m: [2100, 200]
  ambient_c: 65
  terrain: {default: dry_sand}
  hills: [{x: 1900, y: 100, height_m: 300, radius_m: 1800}]
start: {x: 20, y: 100, yaw_deg: 0}
thermal:
  initial_c: {transmission_oil: 112, coolant: 95}
mission:
  behavior: waypoints
  waypoints: [[400, 100], [800, 100], [1200, 100], [1600, 100], [2000, 100]]
  speed_mps: 5.0
  goal_tolerance_m: 3.0
