# Point seeking through a 14 m gap in a wall of buildings: the planner finds the gap, the
# vehicle (3.6 m circumscribed radius) drives through it.
name: narrow_passage
seed: 17
duration_s: 300
vehicle: tracked_15t
world:
  size_m: [200, 160]
  terrain: {default: sandy_loam, regions: []}
  hills: []
  obstacles:
    - {polygon: [[95, 0], [105, 0], [105, 73], [95, 73]]}
    - {polygon: [[95, 87], [105, 87], [105, 160], [95, 160]]}
    - {x: 60, y: 40, radius_m: 1.5}
    - {x: 140, y: 110, radius_m: 1.5}
start: {x: 20, y: 30, yaw_deg: 0}
mission:
  behavior: point
  waypoints: [[180, 130]]
  speed_mps: 4.0
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
