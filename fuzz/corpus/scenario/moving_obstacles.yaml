# Waypoint navigation across the paths of two vehicles that cross the route back and forth:
# the vehicle yields to them (predicted at constant velocity) and goes on when the way is clear.
name: moving_obstacles
seed: 19
duration_s: 300
vehicle: tracked_15t
world:
  size_m: [300, 120]
  terrain: {default: sandy_loam, regions: []}
  hills: []
  obstacles:
    - {radius_m: 1.5, path: [[100, 10], [100, 110]], speed_mps: 3.0, loop: false}
    - {radius_m: 1.5, path: [[190, 110], [190, 10]], speed_mps: 2.5, loop: false}
    - {x: 150, y: 75, radius_m: 1.2}
start: {x: 20, y: 60, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[150, 60], [270, 62]]
  speed_mps: 4.5
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
