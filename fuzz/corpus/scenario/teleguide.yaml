# Tele-guidance: the operator gives headings and speeds over time; the vehicle holds them and
# steers around the trees and the building on its way.
name: teleguide
seed: 23
duration_s: 120
vehicle: tracked_15t
world:
  size_m: [300, 200]
  terrain: {default: grass, regions: []}
  hills: []
  obstacles:
    - {x: 80, y: 50, radius_m: 1.5}
    - {polygon: [[150, 80], [165, 80], [165, 100], [150, 100]]}
start: {x: 20, y: 50, yaw_deg: 0}
mission:
  behavior: teleguide
  waypoints: []
  speed_mps: 4.0
  goal_tolerance_m: 2.0
  hints: [[0, 0, 4], [25, 45, 4], [40, 0, 4], [75, 0, 0]]
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
