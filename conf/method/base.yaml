# Base DMP: trained for the estimated hole pose alone (S = 1, whatever method.scenarios says,
# so one sweep can set S for the robust rows).
name: base
scenarios: 1
