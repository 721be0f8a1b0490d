# A slippery loop: about 460 m of path following on mud, with a clay patch and trees inside the
# loop. Slip is large and changes between the two soils.
name: mud_loop
seed: 3
duration_s: 400
vehicle: tracked_15t
world:
  size_m: [200, 150]
  terrain:
    default: mud
    regions:
      - {soil: clay, polygon: [[120, 100], [200, 100], [200, 150], [120, 150]]}
  hills: []
  obstacles:
    - {x: 100, y: 75, radius_m: 2.0}
    - {x: 70, y: 60, radius_m: 1.0}
    - {x: 130, y: 90, radius_m: 1.0}
start: {x: 30, y: 25, yaw_deg: 0}
mission:
  behavior: path
  waypoints: [[150, 25], [170, 35], [175, 60], [175, 100], [165, 120], [140, 125], [60, 125],
              [35, 115], [25, 90], [25, 50], [30, 30]]
  speed_mps: 4.0
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
