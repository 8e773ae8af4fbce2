# Paired test trials with their own seed, and the success thresholds (SuccessCriteria,
# mcexp.sim.success); eval.mu null: the test world's pad friction is the training task.mu
# (the friction study's cross-test sets it). Every value is the schema's default:
# mcexp.experiment.config.EvalConfig.
