# A slalom of tight turns (legs of 25-30 m, turns of 60-120 degrees) on sandy loam and grass.
name: tight_turns
seed: 13
duration_s: 300
vehicle: tracked_15t
world:
  size_m: [200, 120]
  terrain:
    default: sandy_loam
    regions:
      - {soil: grass, polygon: [[100, 0], [200, 0], [200, 120], [100, 120]]}
  hills: []
  obstacles:
    - {x: 45, y: 60, radius_m: 1.0}
    - {x: 105, y: 60, radius_m: 1.0}
start: {x: 15, y: 30, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[40, 30], [55, 85], [80, 85], [95, 30], [120, 30], [135, 85], [160, 85], [175, 40]]
  speed_mps: 4.0
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
