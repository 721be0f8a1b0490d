default: rule:pid
min_dwell_s: 1.0
confirm_s: 0.25
transfer_tau_s: 0.5
hold_when: {turn_ahead_deg: {above: 30}}
rules:
  - name: corner
    use: mpc:ipopt
    when: {turn_ahead_deg: {above: 30, release: 20}}
  - name: fast
    use: rule:sliding_mode
    when: {speed_mps: {above: 3.0, release: 2.5}, behavior: [waypoints, path]}
  - name: nopath
    use: mpc:nlopt
    when: {has_path: false, slip_max: {below: 0.5}}
