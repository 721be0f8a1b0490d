# The nonlinear MPC (`--controller mpc --solver ipopt|nlopt`): horizon, cost weights, limits and
# the real-time settings. Every key is optional (defaults: mpc/include/vcm/mpc/ocp.hpp, solver.hpp,
# mpc_controller.hpp; step_s, w_cross_track and w_heading here differ from those defaults, tuned
# in closed loop); unknown keys are errors. The backend comes from --solver. Cost terms and
# their units are in docs/MPC.md; the decision variables are the demands of the calibration tables
# (throttle, brake_l, brake_r in [0, 1]), sent through the tables as the rule-based controller does.

# -- Horizon --
horizon: 20                    # N stages
step_s: 0.2                    # h: stage length [s] (N h = 4 s look-ahead: skid steering by braking is slow)

# -- Cost weights (each term a sum over the horizon) --
w_cross_track: 4.0             # per m^2 of lateral offset to the reference segment
w_heading: 1.0                 # per rad^2 of yaw error to the path tangent
w_speed: 1.0                   # per (m/s)^2 of forward-speed error to the guidance setpoint
w_throttle: 0.05               # effort, per (throttle demand)^2
w_brake: 0.1                   # effort, per (brake demand)^2 and track
w_dthrottle: 2.0               # smoothness, per (change of throttle demand per stage)^2
w_dbrake: 2.0                  # smoothness, per (change of brake demand per stage)^2 and track
w_terminal_cross_track: 10.0   # extra on the last stage [1/m^2]
w_terminal_heading: 10.0       # [1/rad^2]
w_terminal_speed: 2.0          # [s^2/m^2]
w_corner: 10.0                 # per m^2 from a corner vertex, on the stage whose reference passes it
corner_min_turn_deg: 30.0      # path vertices turning by more are corners (waypoints are not cut)
w_obstacle: 200.0              # per m^2 of clearance slack (soft obstacle constraint)
w_turn_limit: 200.0            # per (rad/s)^2 of yaw rate beyond what the ground gives at the speed
w_speed_floor: 20.0            # per (m/s)^2 below the speed a corner needs where no pivot is possible

# -- Limits --
clearance_m: 2.5               # d_safe: wanted distance of the reference point to obstacles
min_clearance_m: 1.0           # a solution predicting less than this brakes to a stop
max_speed_mps: 5.556           # speed limit (20 km/h)
speed_limit_decel_mps2: 1.5    # starting above the limit, it is lowered at this rate
rate_throttle_per_s: 2.0       # |d throttle demand / dt| limit [1/s]
rate_brake_per_s: 4.0          # |d brake demand / dt| limit [1/s]

# -- Solver and real time --
max_iterations: 60
tolerance: 1.0e-4
acceptable_tolerance: 1.0e-3
warm_start_multipliers: true   # Ipopt: warm start with the shifted multipliers
budget_fraction: 0.5           # wall-time budget per solve, fraction of the control period
max_failures: 3                # K: consecutive failures before the rule controller takes over
step_max_iterations: 8         # real-time iterations: a solve stops after this many iterations
                               #   and the next step continues from its iterate (0: off)
usable_violation: 0.1          # a stopped iterate violating the constraints by at most this
                               #   (m, m/s, demand) is driven; 0: never (docs/MPC.md)
solve_ahead: false             # solve the next step's OCP on a thread of its own while this
                               #   step's command drives (docs/MPC.md, "Solving ahead")

# -- Offset-free tracking and the stall watchdog --
disturbance_tau_s: 1.0         # observer of the track-speed model's disturbance d_V [s]; 0: off
disturbance_max_mps2: 3.0      # bound on |d_V| [m/s^2]
dead_reckoning_sigma_m: 0.5    # estimate's position 1-sigma beyond which (GNSS outage) the
dead_reckoning_min_scale: 0.5  #   cross-track weights fall as (0.5 m / sigma)^2, not below this
adapt_track_model: true        # fit the track-speed difference model (k_d, c_d) to the soil online:
adapt_tau_s: 5.0               #   forgetting time [s]
adapt_prior_weight: 0.05       #   weight of the identified values [(m/s^2)^2 s]
adapt_kd_scale_max: 12.0       #   k_d scaled within [1, max] ...
adapt_cd_scale_min: 0.2        #   ... c_d within [min, 1/min]
adapt_min_speed_mps: 1.0       #   samples below this mean track speed are skipped
turn_slip_model: true          # the slip difference of a turn, i_R - i_L = delta + kappa D / V_s,
turn_slip_tau_s: 10.0          #   fitted online to the estimator's slips (forgetting time [s]),
turn_slip_prior_gain: 0.3      #   kappa without turns [-]
turn_slip_prior_weight: 0.02   #   the prior's weight [s]
turn_slip_gain_max: 0.8        #   kappa's upper bound [-]
turn_slip_max_ratio: 0.5       #   samples with |D / V_s| above it (spinning) are skipped
turn_slip_min_speed_mps: 1.0   #   samples below this mean track speed are skipped
max_model_slip: 0.8            # a track slipping more (spinning on mud): the rule controller drives
max_cross_track_m: 3.0         # off the path beyond it (or beyond the yaw error below): the rule
max_heading_error_deg: 30.0    #   controller drives until both are back below half
stall_speed_mps: 0.2           # |V_x| below it while driving counts as not moving
stall_time_s: 4.0              # not moving this long: the rule controller drives ...
stall_handover_s: 5.0          # ... for this long [s]

# -- Corners on soft ground (docs/MPC.md, "Corners on soft ground") --
contact_length_m: 3.8          # L of one track [m]
ground_shear_modulus_m: 0.08   # K assumed in the thrust-slip curve: the softest soil's (mud), so a slip
                               #   reads as the lowest traction use it can mean
turn_resistance_ratio: 1.0     # mu_t over the traction coefficient 2 F_max / W (est.)
traction_use_max: 1.0          # F / F_max the outer track may reach in a pivot (saturation)
pivot_rate_radps: 0.5          # yaw-rate limit at standstill where a pivot is possible
min_turn_radius_m: 2.5         # tightest turn while moving (the track gauge B) [m]
ground_slip_tau_s: 1.0         # low-pass of the straight-driving slip [s]
ground_min_speed_mps: 0.5      # the slip (mean of the tracks) is read only above this mean track
ground_max_yaw_rate_radps: 0.05  #   speed and below this yaw rate (driving straight)
turn_decel_mps2: 1.5           # f_r g in a brake-steer turn (f_r 0.15, mud) -> the speed floor
speed_floor_window_s: 10.0     # the floor is capped at the highest setpoint of this long
turn_max_model_slip: 0.95      # spinning-track hand-over in a corner under the floor

# -- Input validation --
very_small_speed_mps: 0.1      # |setpoint| below it: full brake, reset
max_state_age_s: 0.5           # an older estimate is stale: safe command

# -- Files (relative to this one) --
calibration: ../calibration/tracked_15t.yaml   # tables and track_model (vcm identify)
rule: rule.yaml                                # the fallback controller
