# The controller selector (`--controller auto`): which controller drives, from the running
# condition. The rules are tried in order; the first whose conditions all hold picks its
# controller (`use`); when none holds, `default` drives. Candidates: rule:pid (the rule-based
# controller with the PID orientation law), rule:sliding_mode (with the sliding-mode law),
# mpc:ipopt, mpc:nlopt (config/controllers/rule.yaml and mpc.yaml give their gains).
#
# A numeric condition is {above: A} or {below: B}, with an optional release (hysteresis): it
# holds once the value passes the threshold and until it passes the release back.
# Variables: speed_mps, slip_max, slip_mean, position_sigma_m, no_fix_s (time since the position
# sigma last fell: since the last position fix), turn_ahead_deg (the largest turn
# at a path vertex within lookahead_m), cross_track_m, heading_error_deg, mpc_fallback_share
# (share of the steps over window_s in which the MPC drove on a fallback), mpc_solve_ms (the
# MPC's 90th-percentile step time over window_s), mpc_failure_share (the share in which its
# solve failed). Others: behavior: [waypoints|path|point|teleguide], has_path: true|false.
default: mpc:ipopt
min_dwell_s: 3.0      # no switch sooner than this after the last one [s]
transfer_tau_s: 0.5   # the transfer offset decays with this time constant [s]
window_s: 5.0         # the MPC statistics' window (at most 60) [s]
lookahead_m: 20.0     # how far along the path turn_ahead_deg looks [m]
confirm_s: 0.25       # a rule's conditions must hold this long before it switches [s]
# No switch while a corner of more than 30 degrees (the MPC's own corner) is within lookahead_m:
# the incoming controller would start inside the turn without the outgoing one's plan for it
# (measured: the MPC taking over at a corner on soft ground braked to a pivot and stalled).
hold_when:
  turn_ahead_deg: {above: 30}
rules:
  # Tele-guidance: the operator's hints are heading steps, not a path; the rule controller
  # steers to a heading directly.
  - name: teleguide
    use: rule:pid
    when: {behavior: [teleguide]}
  # No reference path: nothing for the MPC to predict along.
  - name: no_path
    use: rule:pid
    when: {has_path: false}
  # Dead reckoning (a GNSS outage: no fix for a second, the position sigma growing): once the
  # estimate's position is uncertain by more than the MPC's own tracking precision (0.15 m rms
  # on the shipped scenarios), its precision is below the estimate's, and its braking on a
  # drifting estimate excites the slip transients that dead reckoning follows least well. (The
  # start, where the sigma falls from the first fix's, is not dead reckoning.)
  - name: dead_reckoning
    use: rule:pid
    when: {position_sigma_m: {above: 0.15, release: 0.1}, no_fix_s: {above: 1.0, release: 0.0}}
  # The MPC's solver keeps failing (no convergence within the budget: its shifted solution or
  # the rule controller drives): the rule controller drives until the window has forgotten the
  # failures. (Its own hand-overs, a spinning track or the end of the path, are not failures:
  # it resumes from them at once, which measured better than holding the rule controller.)
  - name: mpc_failing
    use: rule:pid
    when: {mpc_failure_share: {above: 0.3, release: 0.05}}
