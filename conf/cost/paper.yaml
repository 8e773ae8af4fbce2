# Eq. J_i: alpha = (terminal, friction, squeeze, stability, regularisation);
# d0 = 1 mm, l0 = 25 mm, K0 = diag(k_t, k_t, k_r) (Section V).
alpha: [1.0, 1.0, 1.0, 1.0, 0.001]
d0: 0.001
l0: 0.025
k_t: 10000.0
k_r: 10.0
terminal_length: 0.039
