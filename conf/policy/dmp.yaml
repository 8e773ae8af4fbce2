# DMP of the four pad controls (u1x, u1y, u2x, u2y): basis count, duration T (s), dt (s)
# between set points, and the DMP's own alpha and width. Every value is the schema's default:
# mcexp.experiment.config.PolicyConfig (alpha and width from mcexp.core.dmp.DMP's signature).
