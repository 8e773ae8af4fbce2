# The paper's camera: sigma_x = sigma_y = 0.34 mm, sigma_theta = 3.63 degrees.
name: camera
sigma_xy: 0.00034
sigma_theta_deg: 3.63
