# @package _global_
# The training-free baselines beside Table I (not in the paper): the straight insertion and the
# spiral search (conf/method/straight.yaml, spiral.yaml) on every Table I row of the task, with
# the training seeds 0, 1, 2: each seed's own held-out trials, the same as Table I's jobs of
# that seed (eval.seed and seed pair them). Nothing is trained, so a job takes seconds.
# The task comes from the command line, before the experiment:
#   python -m mcexp +task=pih +experiment=baselines -m hydra.sweep.dir=results/pih_baselines
# (its chamfer ratios are the task's own sweep's: conf/task/pih.yaml, mmpih.yaml).
study: baselines

hydra:
  sweeper:
    params:
      method: straight,spiral
      seed: 0,1,2
