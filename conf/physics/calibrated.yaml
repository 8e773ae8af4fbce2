# MuJoCo physics shared by every task and row (calibrated once; see the book's "Calibration").
# k_c: the pads' impedance (N/m), damping (N s/m); 2.5 ms steps (the timestep study's choice:
# mcexp fidelity, the book's "Performance") with a 4 ms contact time constant.
kc: 1000.0
damping: 20.0
gravity: 9.81
timestep: 0.0025
contact_timeconst: 0.004
settle_time: 0.5
threads: null
