# Five laps of a 100 m x 60 m rectangle on gravel at 5 m/s (about five minutes): the looping
# mission of bench/drive_loop_period.sh.
name: loop_5min
seed: 5
duration_s: 420
world:
  size_m: [160, 120]
  terrain: {default: gravel, regions: []}
  hills: []
  obstacles: []
start: {x: 30, y: 30, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[130, 30], [130, 90], [30, 90], [30, 30],
              [130, 30], [130, 90], [30, 90], [30, 30],
              [130, 30], [130, 90], [30, 90], [30, 30],
              [130, 30], [130, 90], [30, 90], [30, 30],
              [130, 30], [130, 90], [30, 90], [30, 30]]
  speed_mps: 5.0
  goal_tolerance_m: 3.0
