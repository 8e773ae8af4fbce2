# The default budget: 24 updates and no early stop, so that a job with R = 15 on S = 20 poses
# simulates 24 x (R + 1) x S = 24 x 16 x 20 = 7,680 training rollouts (about 8k), every job
# the same. The robust methods spend the same 7,680 as R = 7 in 48 updates
# (conf/method_optimizer_budget/: the samples study's verdict); base keeps R = 15 in 24.
# Under the tips' terminal cost (cost=tip) the cost is flat across the misses (each saturates
# at C), so the incumbent can stall for several updates before it finds the next insertion:
# the convergence rule of budget=fast stopped such trainings early (pih 0.385, seed 0: after
# 11 updates at 11 of 20 against 18 of 20 after 25, on trials of eval.seed=7, not Table I's).
# The options compared for this budget are the book's "Terminal cost" chapter's.
updates: 24
patience: 24
