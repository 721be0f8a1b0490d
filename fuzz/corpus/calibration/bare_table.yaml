x: [0.0, 0.5, 1.0]
y: [1.0, 0.4, 0.0]
description: decreasing
