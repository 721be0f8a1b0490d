law: sliding_mode
smc_gain: 0.5
