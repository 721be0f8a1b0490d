sensors:
  brake_l: {derate_c: 300, limit_c: 200}
