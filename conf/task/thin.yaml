# @package _global_
# The stability study's thin handle: 20 mm wide, so squeezing 25 mm per side crosses the
# controls, (u1 - u2)·(c1 - c2) < 0 (Eq. c_st:dual).
task:
  name: thin
  n_pegs: 1
  grasp_width: 0.02
  chamfer_ratio: 0.385
  mu: 0.6
