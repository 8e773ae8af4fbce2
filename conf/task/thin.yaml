# @package _global_
# The stability study's thin handle (Section V-C): a 20 mm handle on top of the peg, so
# r = 10 + 8 mm < l0 = 25 mm and squeezing toward l0 crosses the controls,
# (u1 - u2)·(c1 - c2) < 0 (Eq. c_st:dual). The start squeezes 10 mm per side: stable.
task:
  name: thin
  grasp_width: 0.02
  squeeze: 0.01
