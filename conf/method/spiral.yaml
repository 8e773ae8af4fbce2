# Spiral search (not in the paper; mcexp.core.spiral): the industry's blind search as an open-loop
# set-point trajectory, trained on nothing. In this planar scene it is the lateral projection
# x = r cos φ of an Archimedean spiral r = p φ / 2π in the fixture's top face: both pads move
# together while pressing the peg down; tilt is left to the grasp's compliance. Its rule, chosen
# once from the scene and the camera's error and tuned on no test trial, is the schema's
# defaults (mcexp.core.spiral.SpiralRule, mcexp.experiment.config.SpiralMethodConfig):
#   pitch p = pitch_captures (1) x the chamfer's capture width 2 c + clearance
#   outer radius R = radius_sigmas (2) x the bore entrance's lateral standard deviation
#   turns N = R / p, over the middle search (0.5) of the policy's duration, at an even speed
#   push = push_grip (0.5) x task.mu x task.squeeze below the tips' contact with the top face
#   phases: descent (0.25) to the search height, search, then back to the estimate and down
#   to the insertion goal uT.
defaults:
  - /schema/method_spiral@_here_
  - _self_
