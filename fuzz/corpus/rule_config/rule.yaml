# Gains and thresholds of the rule-based MIMO controller (`--controller rule`), the names of the
# original design's pseudocode in brackets. Every key is optional (defaults: the values below, also
# in control/include/vcm/control/rule_controller.hpp); unknown keys are errors.

# -- Speed controller --
max_speed_mps: 5.556            # [MaxSpeed] setpoints are truncated to it (20 km/h)
very_small_speed_mps: 0.1       # [very small setpoint] below: full brake, idle throttle, reset
overspeed_little_mps: 0.3       # ["a little bit too fast"] up to this over-speed the PID throttle acts
overspeed_much_mps: 0.8         # ["much too fast"] beyond it: throttle 0, P brake; between: coast
speed_kp: 0.35                  # throttle demand per m/s of speed error
speed_ki: 0.12                  # throttle demand per m of integrated speed error
speed_kd: 0.0                   # throttle demand per m/s^2
throttle_integral_min: 0.0      # [0 %] clamp of the integrator's contribution to the throttle
throttle_integral_max: 1.0      # [100 %]
overspeed_brake_kp: 0.4         # mean brake demand per m/s of over-speed beyond overspeed_much_mps

# -- Orientation controller --
law: pid                        # pid | sliding_mode
exception_error_deg: 135        # ["much too large"] orientation error that raises the EXCEPTION
exception_persist_s: 10         # an EXCEPTION held this long brakes the vehicle to a stop
orient_kp: 1.2                  # differential brake per rad of orientation error, at the reference speed
orient_ki: 0.03                 # per rad s
orient_kd: 0.8                  # per rad/s of yaw-rate error (desired minus measured)
# [variable orientation control parameters]
#   kp = orient_kp * f(v) * g(|e|),  kd = orient_kd * f(v),  ki = orient_ki
#   f(v) = clamp(schedule_speed_ref_mps / max(|v|, schedule_speed_min_mps), factor_min, factor_max)
#   g(e) = 1 + schedule_error_gain * min(|e| / schedule_error_ref, 1)
schedule_speed_ref_mps: 4.0
schedule_speed_min_mps: 1.0
schedule_factor_min: 0.6
schedule_factor_max: 2.0
schedule_error_gain: 1.0
schedule_error_ref_deg: 45
orient_integral_max: 0.5        # [0 %..50 %] clamp of the integrator's contribution (either sign)
integrator_reset_error_deg: 10  # [greater than 10 degree] reset the integrator above this error
smc_lambda: 1.5                 # sliding mode: surface s = e_dot + lambda e [1/s]
smc_gain: 0.8                   # sliding mode: switching gain (brake fraction)
smc_boundary: 0.15              # sliding mode: boundary layer on s [rad/s], against chattering

# -- Brake mixing --
mixing_factor: 2.0              # [twice] mean brake > factor * |orientation control|: mix both

# -- Input validation --
max_state_age_s: 0.5            # an older estimate is stale: safe command

# -- Calibration tables (written by `vcm identify`), relative to this file --
calibration: ../calibration/tracked_15t.yaml
