# Tuning of the Kalman-filter estimator (`--estimator slip` and `--estimator noslip`; noslip is
# the same filter with the slips fixed at zero). Every key is optional (defaults: the values
# below, also in estimation/include/vcm/estimation/slip_ekf.hpp and slip_estimator.hpp); unknown
# keys are errors. SI units, angles in rad, noise densities per sqrt(s). docs/ESTIMATOR.md says
# how each was chosen. The vehicle's geometry and the encoders' resolution come from the
# scenario, not from here.

# -- Process noise (continuous-time densities)
position_noise: 0.01              # [m/sqrt(s)]
position_noise_per_speed: 0.003   # extra [m/sqrt(s) per m/s of forward speed]
slip_mean_walk: 0.002             # mean slip (i_L + i_R)/2 random walk [1/sqrt(s)]
slip_mean_walk_with_accel: 0.002  # ... in its place while the accelerometers take part
slip_mean_walk_per_accel: 0.1     # ... plus this per m/s^2 of mean track acceleration beyond the deadband
slip_accel_deadband: 0.1          # [m/s^2]
slip_mean_walk_per_slip: 0.05     # ... plus this times |mean slip| [1/sqrt(s)]
slip_diff_walk: 0.15              # slip difference i_R - i_L random walk [1/sqrt(s)]
slip_turn_rise: 0.11              # h of the mean slip's rise in a turn, (h/m) d^2; 0: off
slip_turn_rise_min_slip: 0.02     # below this mean slip the rise fades to 0
slip_track_accel_walk: 0.5        # each track's slip walk per (1 - i)|a|/V [sqrt(s)]
side_slip_walk: 0.003             # i_s random walk [1/sqrt(s)]
# Dead reckoning (no GNSS fix for gnss_timeout_s): in place of the three above (a transient that
# follows a throttle step comes back when the step is over; summed as a walk it would make the
# covariance outgrow the error many times over and declare the estimate lost)
slip_mean_walk_per_accel_dr: 0.02
slip_track_accel_walk_dr: 0.1
side_slip_walk_dr: 0.001
gyro_noise_density: 2.0e-4        # [rad/s/sqrt(Hz)]
gyro_bias_walk: 5.0e-5            # [rad/s/sqrt(s)]
attitude_walk: 0.1                # roll and pitch random walk [rad/sqrt(s)]
project_on_slope: true            # horizontal motion times cos(pitch)

# -- Accelerometers of a 6-axis IMU (the speed over ground between GNSS fixes; slip only;
# docs/ESTIMATOR.md, "Accelerometers, laser odometry, dead reckoning").
use_accelerometers: true
accel_noise_density: 0.0015          # specific force white noise at standstill [m/s^2/sqrt(Hz)]
accel_vibration_density_per_mps: 0.005  # ... plus this per m/s of speed (the tracks' vibration)
accel_bias_walk: 1.5e-4              # x and y bias random walk [m/s^2/sqrt(s)]
initial_accel_bias_sigma_mps2: 0.01  # [m/s^2]
accel_bias_max_mps2: 0.1
speed_link_sigma_mps: 0.03           # body speed against the track model's, beyond the slips' walk
lateral_accel_model_sigma_mps2: 0.05 # f_y = w_z v + b_ay + g sin(roll): what it leaves out

# -- Measurement noise
gyro_sigma_radps: 0.002           # 1-sigma per gyro sample
yaw_rate_model_sigma_radps: 0.004 # instantaneous gyro against interval-mean track speeds
attitude_sigma_rad: 0.003         # IMU roll and pitch 1-sigma
gnss_velocity_sigma_mps: 0.05     # per ENU component at HDOP 1
# Per fix kind, 1-sigma per axis at HDOP 1 [m], used when a fix reports no sigma of its own.
sigma_gps_m: 2.5
sigma_dgps_m: 0.5
sigma_rtk_float_m: 0.2
sigma_rtk_fixed_m: 0.02
gnss_sigma_floor_m: 0.01          # no fix is trusted more than this

# -- Bounds (the random walks are clamped after every correction)
slip_min: -1.0
slip_max: 1.0
side_slip_max: 0.5
gyro_bias_max_radps: 0.05
attitude_max_rad: 1.2

# -- Where the slips are undefined
slip_hold_speed_mps: 0.1          # a track's slip is held below this track speed
free_track_speed_mps: 0.5         # a track slower than this while the other is faster is free
free_track_ratio: 0.7             # ... or slower than this fraction of the other's speed; 0: absolute only
free_track_slide_slip: -0.3       # without GNSS a ratio-proposed track becomes free only if its slip is below this; 1: the ratio alone
free_track_by_gnss: true          # the GNSS velocity picks the free track (the rule above: false)

# -- Gating
gate_probability: 0.9995          # chi-square quantile beyond which a measurement is rejected
gate_force_after: 10              # after this many rejections in a row, the next one is applied

# -- Initial 1-sigma (at the first GNSS fix)
initial_yaw_sigma_rad: 0.05       # around the mission's declared start heading
course_yaw_sigma_rad: 0.2         # when the yaw comes from a GNSS course instead
initial_slip_sigma: 0.1
initial_side_slip_sigma: 0.01
initial_gyro_bias_sigma_radps: 0.005
initial_attitude_sigma_rad: 0.02

# -- Integration
max_step_s: 0.02                  # longer predictions are split into steps of at most this

# -- Message history and health
history_s: 1.0                    # how far back late messages are re-applied
max_messages: 8192                # hard cap of the message history
max_lookahead_s: 0.5              # an input sample further ahead than this is a gap
gnss_timeout_s: 1.0               # no accepted fix for this long: degraded (dead reckoning)
encoder_timeout_s: 0.25           # no encoder reading for this long: lost (the vehicle stops)
imu_timeout_s: 0.25               # no IMU reading for this long: lost
lost_position_sigma_m: 10.0       # position 1-sigma beyond this: lost
lost_yaw_sigma_rad: 0.5           # yaw 1-sigma beyond this: lost
max_track_speed_mps: 25.0         # encoder speeds beyond this are refused
accel_filter_s: 0.1               # time constant of the track speed and acceleration low-passes
free_track_choice_horizon_s: 0.35 # no GNSS velocity for this long: the speed rule alone picks the free track
track_heading_distance_m: 5.0     # after a reset without a heading: the shortest GNSS chord that gives one [m]
max_motion_interval_s: 0.5        # laser odometry over a longer interval is refused [s]
# A change of the ground seen by the accelerometers: the speed link's innovations over a window
# summing beyond this many sigmas raise the mean slip's variance by (boost x sum / speed)^2
link_window_s: 1.0
link_change_sigmas: 2.5
link_boost: 2.0
