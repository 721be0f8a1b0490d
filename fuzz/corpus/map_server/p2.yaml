image: map.pgm
resolution: 0.5
origin: [1.0, -2.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196

#PGM#
P2
# comment
3 2
255
0 255 128
255 254 255
