# No pose error: the hole is where the camera says (sigma_xy = sigma_theta_deg = 0); the frame
# and pivot_depth are the schema's (PoseUncertainty's) defaults, mcexp.core.uncertainty.
name: none
sigma_xy: 0.0
sigma_theta_deg: 0.0
