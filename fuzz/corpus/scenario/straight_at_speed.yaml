# A 500 m straight on gravel at the semi-autonomous speed limit (20 km/h), with a gentle dog-leg.
name: straight_at_speed
seed: 11
duration_s: 200
vehicle: tracked_15t
world:
  size_m: [600, 100]
  terrain: {default: gravel, regions: []}
  hills: []
  obstacles:
    - {x: 200, y: 40, radius_m: 1.0}
    - {x: 400, y: 62, radius_m: 1.0}
start: {x: 20, y: 50, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[300, 50], [560, 56]]
  speed_mps: 5.5
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
