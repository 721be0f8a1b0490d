# The built-in default mission (compiled into vcm; `vcm sim` with no --scenario runs it).
# About 520 m of waypoint navigation over grass, sandy loam, a mud patch at the second turn and
# the flank of a hill, with trees beside the route.
name: default
seed: 1
duration_s: 400
vehicle: tracked_15t
world:
  size_m: [300, 200]
  terrain:
    default: sandy_loam
    regions:
      - {soil: grass, polygon: [[0, 0], [130, 0], [130, 60], [0, 60]]}
      - {soil: mud, polygon: [[160, 55], [230, 55], [230, 100], [160, 100]]}
      - {soil: gravel, polygon: [[90, 140], [180, 140], [180, 200], [90, 200]]}
  hills:
    - {x: 230, y: 150, height_m: 4.0, radius_m: 35}
  obstacles:
    - {x: 60, y: 32, radius_m: 1.2}
    - {x: 95, y: 12, radius_m: 1.0}
    - {x: 150, y: 35, radius_m: 1.5}
    - {x: 205, y: 70, radius_m: 1.2}
    - {x: 265, y: 130, radius_m: 1.0}
    - {x: 150, y: 175, radius_m: 1.5}
    - {polygon: [[75, 110], [90, 110], [90, 125], [75, 125]]}
start: {x: 20, y: 20, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[110, 25], [180, 70], [250, 110], [200, 170], [100, 160], [40, 100]]
  speed_mps: 5.0
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
