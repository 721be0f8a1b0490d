derating: false
stale_s: 2
sensors:
  coolant: {derate_c: 90, limit_c: 100, resume_c: 80}
