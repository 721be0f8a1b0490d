# The 15-tonne tracked vehicle as the vehicle-side runtime knows it (the encoders report their
# resolution and sprocket radius themselves; on the wire they come from here).
name: tracked_15t
track_gauge_m: 2.5   # between the track centre lines
length_m: 6.5        # footprint (hull)
width_m: 3.1         # footprint (over the tracks)
encoder_counts_per_rev: 4096   # sprocket encoders
sprocket_radius_m: 0.35        # r_s
gnss_errors_correlated: true  # a real receiver: code multipath (the estimator's GNSS bias states)
