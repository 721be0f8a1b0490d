# A 30 s GNSS outage in the middle of a slippery turn on mud: about 100 m straight on mud, a
# 90-degree curve (two arcs, radius about 25 m) and 90 m north, all on mud with a clay strip
# before the turn (the slip changes on the soil boundary and again in the turn). The outage
# [t0, t1) starts on the straight before the curve and ends after it, so the estimator dead
# reckons through the whole turn with the slips it had learnt.
name: gnss_outage_mud_turn
seed: 11
duration_s: 300
vehicle: tracked_15t
world:
  size_m: [240, 200]
  terrain:
    default: mud
    regions:
      - {soil: clay, polygon: [[40, 0], [60, 0], [60, 200], [40, 200]]}
  hills: []
  obstacles:
    - {x: 60, y: 45, radius_m: 1.0}
    - {x: 175, y: 60, radius_m: 1.5}
start: {x: 20, y: 30, yaw_deg: 0}
mission:
  behavior: path
  waypoints: [[110, 30], [128, 33], [143, 42], [153, 56], [157, 72], [158, 90], [158, 170]]
  speed_mps: 4.0
  goal_tolerance_m: 2.0
sensors:
  gnss: {rate_hz: 10, sigma_m: 0.3, fix: dgps, outages: [[18, 48]]}
  imu: {rate_hz: 100}
  encoders: {rate_hz: 50}
