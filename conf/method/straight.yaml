# The straight insertion (not trained): the DMP with Θ = 0, from the settled grasp straight down
# to a full insertion at the estimated hole pose, as `mcexp probe` runs it and as every job
# reports it beside its policy (success_straight). A Table I row's baseline: the job only tests.
name: straight
