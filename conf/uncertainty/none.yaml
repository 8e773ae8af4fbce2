name: none
sigma_xy: 0.0
sigma_theta_deg: 0.0
