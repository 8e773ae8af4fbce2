# The calibration study's declared grid (mcexp calibration; the
# `calibration` stage of dvc.yaml). Quantities the paper leaves open, each with the physical
# range it may take and why; the grid's values lie inside that range. One set of values serves
# every Table I row: the fit is the binomial likelihood of the paper's five simulated base
# counts under the straight insertion (the untrained base DMP), on pose trials of the
# calibration's own seed, never the Table I test trials (eval.seed).
seed: 7301      # generator entropy [seed, row index]; Table I tests draw from [2024, training seed]
trials: 100     # pose trials per Table I row and grid cell (the same poses in every cell)

# Set for every cell without fitting (none: the fitted quantities are the only change).
fixed: {}

# Considered and not changed, with the evidence (mcexp probe KEY=VALUE):
# k_c = 5000 N/m would make the grasp's Hessian the paper's reference K0 = diag(1e4, 1e4, 10)
# (Eq. Hessian, 2 k_c = k_t). It does not move the fit: at a 300 mm peg the straight
# insertion's counts are the same at 1000 and 5000 N/m (53, 42, 22, 35, 22 of 60), and at
# 500 mm the deviance is 2.0 at 5000 (with 0.5 kg) against 3.4 at 1000. It would break the
# pads' quasi-static contact: 25 mm of squeeze (the cost's l0) then presses 122 N, the pads'
# pivots sit 1.0 mm from the model's contact points c(z) (0.19 mm at 1000 N/m), and the model's
# tangential pad force k_c (u - c(z)) is 2.8 times the measured one (6.7 N against 2.45 N with
# the 500 mm peg at rest; 0.69 against 0.74 N at 1000 N/m; tests/test_physics.py's spring
# check fails), where the friction cone cost needs it. K0 stays the cost's reference
# stiffness, k_c stays 1000 N/m.

# Fitted: at most three quantities, one value each for every row.
quantities:
  peg_length:
    values: [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6]
    range: [0.05, 0.6]
    unit: m
    reason: >-
      the paper gives the peg's width (78 mm, through the chamfer-to-peg ratios) and not its
      length; under the paper's error model (Eq. Phi, the object's target pose) the length
      sets the lever between the error's rotation centre (the grasp centre) and the bore
      entrance, and with it how far sideways a 3.63 degree error moves the hole
  mu_hole:
    values: [0.1, 0.2, 0.3, 0.5]
    range: [0.1, 0.5]
    unit: ""
    reason: >-
      peg-on-hole friction is not stated (only the pads' mu); printed plastic on printed
      plastic lies between about 0.2 and 0.5, a smooth or lubricated finish down to 0.1
  clearance:
    values: [0.00025, 0.0005, 0.001]
    range: [0.00025, 0.001]
    unit: m
    reason: >-
      the fit of a printed peg in a printed hole is not stated; 0.25 to 1 mm spans a tight
      to a loose print tolerance
