# The 15-tonne tracked vehicle as the vehicle-side runtime knows it (the encoders report their
# resolution and sprocket radius themselves).
name: tracked_15t
track_gauge_m: 2.5   # between the track centre lines
length_m: 6.5        # footprint (hull)
width_m: 3.1         # footprint (over the tracks)
