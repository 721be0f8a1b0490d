# A traverse along the flank of a 12 m hill (roll up to about 12 degrees at the steepest point),
# then up and across it (pitch and roll together), on sandy loam with a grass top.
name: sloped_traverse
seed: 5
duration_s: 450
vehicle: tracked_15t
world:
  size_m: [300, 220]
  terrain:
    default: sandy_loam
    regions:
      - {soil: grass, polygon: [[110, 90], [190, 90], [190, 150], [110, 150]]}
  hills:
    - {x: 150, y: 120, height_m: 12.0, radius_m: 90}
  obstacles:
    - {x: 100, y: 60, radius_m: 1.2}
    - {x: 215, y: 88, radius_m: 1.0}
start: {x: 20, y: 75, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[150, 75], [280, 75], [280, 190], [150, 190], [60, 130]]
  speed_mps: 4.5
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
