# DMP of the four pad controls (u1x, u1y, u2x, u2y): basis count, duration T (s), dt (s).
n_basis: 8
duration: 2.0
dt: 0.01
alpha: 25.0
