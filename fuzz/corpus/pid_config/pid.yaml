# The conventional PID baseline (`--controller pid`, control/pid_controller.hpp): every key
# optional (the defaults of PidControllerOptions). With `calibration:` its throttle and brake
# demands go through the same identified calibration tables as the rule controller's, so that a
# comparison of the two compares their control laws; without it (as shipped) they are sent as
# they are. Shipped without: with the tables and these gains (tuned on the raw brakes) `pid`
# turns harder, and the estimator's acceptance figures, set on the raw `pid`'s runs, do not hold
# (docs/CONTROLLERS.md); a copy of config/ with the line below uncommented (VCM_CONFIG_DIR) is
# the fair baseline.
speed_kp: 0.25              # [1/(m/s)] speed error to throttle
speed_ki: 0.05
speed_kd: 0.0
throttle_integral_max: 0.6  # anti-windup clamp of the integral's share
overspeed_band_mps: 0.5     # brake only beyond this over-speed
overspeed_brake_gain: 0.3   # brake per m/s beyond the band
heading_kp: 1.6             # [1/rad] heading error to differential brake
heading_ki: 0.05
heading_kd: 0.4             # [1/(rad/s)] on the yaw rate
heading_integral_max: 0.2
stop_speed_mps: 0.05        # setpoints below this: full brake
max_speed_mps: 5.556        # 20 km/h
# calibration: ../calibration/tracked_15t.yaml
