rules:
  - name: a
    use: rule:pid
    when: {speed_mps: {above: 1, release: 2}}
