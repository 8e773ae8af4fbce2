# A reality-gap proxy for the paper's hardware (two 2-DOF HEBI linkages, printed parts, an
# AprilTag camera): each test trial draws its own physics from these ranges and one camera bias
# is shared by every trial of a run (mcexp.core.world). Why each value: the book's chapter "The
# reality gap". Relative ranges are fractions of the model's value (0.3 is ±30 %).
name: proxy
pad_mu: 0.3           # pad–object friction, each pad its own draw
hole_mu: 0.3          # peg–hole friction
kc: 0.2               # impedance stiffness k_c, each arm its own draw
damping: 0.3          # impedance damping, each arm its own draw
mass: 0.2             # object mass and inertia
grasp_offset: 0.001   # m: where the handles sit along the peg
latency: 0.02         # s: set points applied 0–20 ms late
setpoint_noise: 1.0e-4  # m: white noise on every set point (one standard deviation)
camera_bias_xy: 5.0e-4      # m: the run's bias of the hole estimate, uniform within ±
camera_bias_theta_deg: 1.0  # degrees: the same for the orientation
