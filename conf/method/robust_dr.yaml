# Robust DMP with domain randomisation of the model: each of the S scenarios draws a hole pose
# (as robust does, the same poses for one seed) and its own physics from the world's ranges
# (world=proxy). Not in the paper. S: the schema's default (mcexp.experiment.config).
name: robust_dr
