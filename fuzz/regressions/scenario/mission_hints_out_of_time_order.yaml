mission:
  behavior: teleguide
  hints: [[0, 0, 4], [25, 45, 4], [4, 0, 4]]
