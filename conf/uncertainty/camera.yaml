# The paper's camera (Section V-D): sigma_xy = 0.34 mm, sigma_theta_deg = 3.63, on the object's
# target pose z_tgt (Eq. Phi). The values are the schema's defaults, defined once in
# mcexp.core.uncertainty; override any of them here or on the command line:
#   uncertainty.frame=target|entrance|fixture  uncertainty.pivot_depth=0.05 (m, fixture)
