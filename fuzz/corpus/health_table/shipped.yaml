# The health monitor's table for tracked_15t (app/include/vcm/app/health_monitor.hpp; reasoning
# in docs/HEALTH.md). Temperatures in deg C.
#   derate_c   from here the speed limit (and, where throttle_at_limit < 1, the throttle) is scaled
#              down, linearly to speed_factor_at_limit (throttle_at_limit) at limit_c
#   limit_c    a controlled stop, held until the temperature is back at resume_c (default derate_c)
#   hysteresis_c  the derating comes back only this far below the temperature that set it
derating: true
stale_s: 5.0             # a sensor heard once and then not for this long is stale
stale_speed_factor: 0.5  # the speed limit's factor while one is stale
sensors:
  coolant:          {derate_c: 103, limit_c: 110, hysteresis_c: 3, speed_factor_at_limit: 0.4, throttle_at_limit: 0.6}
  transmission_oil: {derate_c: 115, limit_c: 125, hysteresis_c: 4, speed_factor_at_limit: 0.3, throttle_at_limit: 0.7}
  brake_l:          {derate_c: 250, limit_c: 400, hysteresis_c: 20, speed_factor_at_limit: 0.15}
  brake_r:          {derate_c: 250, limit_c: 400, hysteresis_c: 20, speed_factor_at_limit: 0.15}
  electronics:      {derate_c: 80, limit_c: 90, hysteresis_c: 2, speed_factor_at_limit: 0.6}
  computer:         {derate_c: 90, limit_c: 100, hysteresis_c: 3, speed_factor_at_limit: 0.6}
