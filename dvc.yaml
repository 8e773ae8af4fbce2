# The paper's experiments as a DVC pipeline: `make repro` (or `dvc repro` inside .venv).
# Each experiment stage is one Hydra sweep into a fixed folder under results/; Hydra composes
# the configs, DVC records every stage's inputs and outputs and reruns what changed.
# Every stage's output but the report's and the book's is committed to git (cache: false):
# there is no DVC remote, and a fresh clone then holds the hours of training that the book
# reads, with `dvc status` saying whether they are still the code's. The report's figures
# (about 20 MB) and the book's pages stay in DVC's local cache; they take minutes to rebuild.
stages:
  pih:
    cmd: python -m mcexp +task=pih -m hydra.sweep.dir=results/pih
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    params:
      - conf/task/pih.yaml:
      - conf/optimizer/pibb.yaml:
    outs:
      - results/pih:
          cache: false
  mmpih:
    cmd: python -m mcexp +task=mmpih -m hydra.sweep.dir=results/mmpih
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    params:
      - conf/task/mmpih.yaml:
      - conf/optimizer/pibb.yaml:
    outs:
      - results/mmpih:
          cache: false
  # Table I's robust rows under the paper's literal terminal cost (cost=paper, Eq. Phiz at the
  # grasp centre), trained as the default's: the departure's effect, and the policies that stop
  # short that the terminal study (mcexp terminal) prices.
  pih_paper:
    cmd: python -m mcexp +task=pih -m method=robust cost=paper hydra.sweep.dir=results/pih_paper
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_paper:
          cache: false
  mmpih_paper:
    cmd: >-
      python -m mcexp +task=mmpih -m method=robust cost=paper
      hydra.sweep.dir=results/mmpih_paper
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_paper:
          cache: false
  # The same Table I under the entrance frame (a rotation error tilts the bore about its own
  # mouth), one training seed: the comparison that shows why the frame matters.
  pih_entrance:
    cmd: >-
      python -m mcexp +task=pih -m uncertainty.frame=entrance seed=0
      hydra.sweep.dir=results/pih_entrance
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_entrance:
          cache: false
  mmpih_entrance:
    cmd: >-
      python -m mcexp +task=mmpih -m uncertainty.frame=entrance seed=0
      hydra.sweep.dir=results/mmpih_entrance
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_entrance:
          cache: false
  # Robust training with domain randomisation (not in the paper): the Table I rows and seeds,
  # each scenario with its own physics from the proxy world's ranges; tested in sim and proxy.
  pih_dr:
    cmd: >-
      python -m mcexp +task=pih -m method=robust_dr world=proxy
      hydra.sweep.dir=results/pih_dr
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    params:
      - conf/world/proxy.yaml:
    outs:
      - results/pih_dr:
          cache: false
  mmpih_dr:
    cmd: >-
      python -m mcexp +task=mmpih -m method=robust_dr world=proxy
      hydra.sweep.dir=results/mmpih_dr
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    params:
      - conf/world/proxy.yaml:
    outs:
      - results/mmpih_dr:
          cache: false
  # Table I in the scene from before the calibration study (physics=uncalibrated: a 50 mm peg),
  # with Table I's 3 training seeds (the task's sweep), so that its rows are judged as Table I's
  # are, by the median over seeds: what the calibration changed, on the same code.
  pih_uncalibrated:
    cmd: >-
      python -m mcexp +task=pih -m physics=uncalibrated
      hydra.sweep.dir=results/pih_uncalibrated
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_uncalibrated:
          cache: false
  mmpih_uncalibrated:
    cmd: >-
      python -m mcexp +task=mmpih -m physics=uncalibrated
      hydra.sweep.dir=results/mmpih_uncalibrated
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_uncalibrated:
          cache: false
  # The robust DMP of pih_uncalibrated's worst row (0.385) trained in the earlier shape, R = 15
  # samples in 24 updates (the same 7,680 rollouts): what the samples study's R = 7, judged in
  # the calibrated scene only, changed there. A diagnostic of a missed target, read by no choice
  # (make study).
  pih_uncalibrated_r15:
    cmd: >-
      python -m mcexp +task=pih -m physics=uncalibrated method=robust task.chamfer_ratio=0.385
      seed=0,1,2 optimizer.popsize=15 budget.updates=24 budget.patience=24
      hydra.sweep.dir=results/pih_uncalibrated_r15
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_uncalibrated_r15:
          cache: false
  # The training-free baselines (not in the paper): the straight insertion and the spiral search
  # (conf/experiment/baselines.yaml) on the Table I rows and seeds, each seed on the same held-out
  # trials as its Table I jobs in results/pih and results/mmpih. Seconds per job, no training.
  pih_baselines:
    cmd: >-
      python -m mcexp +task=pih +experiment=baselines -m
      hydra.sweep.dir=results/pih_baselines
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_baselines:
          cache: false
  mmpih_baselines:
    cmd: >-
      python -m mcexp +task=mmpih +experiment=baselines -m
      hydra.sweep.dir=results/mmpih_baselines
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_baselines:
          cache: false
  # The calibration study: the declared grid (conf/calibration.yaml) of the straight insertion
  # on its own pose trials, fitted to the paper's five base counts; then the trained base DMPs
  # of Table I on the same calibration poses (never their test trials).
  calibration:
    cmd: >-
      mcexp calibration --out results/calibration
      --trained results/pih results/mmpih
    deps:
      - mcexp
      - conf/calibration.yaml
      - results/pih
      - results/mmpih
    outs:
      - results/calibration:
          cache: false
  # The training study (not part of the book's pipeline: `make study`, about 6 min): the
  # exploration scale, the elitist update and CMA-ES on the largest and smallest pih chamfer.
  training:
    cmd:
      - python -m mcexp +experiment=training -m hydra.sweep.dir=results/training/pibb
      - python -m mcexp +experiment=training_cmaes -m hydra.sweep.dir=results/training/cmaes
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/training:
          cache: false
  # Twice the default budget (not part of the book's pipeline: `make study`; 21 min on the
  # 2-core VM): every Table I robust job trained for 96 updates of R = 7 (15,360
  # training rollouts) instead of the default's 48, each the same training carried on (its
  # first 48 updates are the recorded job's), then paired trial by trial with the recorded jobs (mcexp compare), its learning
  # curves on the validation poses (mcexp validation) and its verdicts against the
  # training-free baselines (mcexp baselines). The book's "Terminal cost" chapter shows it
  # where it is present.
  budget:
    cmd:
      - >-
        python -m mcexp +task=pih -m method=robust budget.updates=96 budget.patience=96
        hydra.sweep.dir=results/budget/pih
      - >-
        python -m mcexp +task=mmpih -m method=robust budget.updates=96 budget.patience=96
        hydra.sweep.dir=results/budget/mmpih
      - mcexp compare results/pih results/budget/pih --out results/budget/compare/pih
      - mcexp compare results/mmpih results/budget/mmpih --out results/budget/compare/mmpih
      - >-
        mcexp validation results/budget/pih results/budget/mmpih --method robust
        --out results/budget/validation
      - >-
        mcexp baselines results/budget/pih results/budget/mmpih results/pih_baselines
        results/mmpih_baselines --out results/budget/baselines
    deps:
      - mcexp
      - conf
      - results/pih
      - results/mmpih
      - results/pih_baselines
      - results/mmpih_baselines
    outs:
      - results/budget:
          cache: false
  # Samples per update at the default budget (not part of the book's pipeline: `make study`; 31
  # min on the 2-core VM for the three options, 15 more for the earlier default by name): every Table I robust job trained with the same 7,680 training rollouts
  # in more, smaller updates: R = 7 samples (48 updates) with the default's decay of the
  # exploration per update (0.95) or per rollout (0.975, about 0.95^(8/16)), and R = 3 (96 updates)
  # with the per-rollout decay (0.9875). Judged on each seed's validation poses only (mcexp
  # validation); their held-out trials are eval.seed=7's, never Table I's. The rule, set before
  # these runs: the option with the most validation successes after its last update (15 jobs x 20
  # poses) replaces the default (then R = 15 in 24 updates, the Table I jobs of that time;
  # popsize15_decay0.95 below trains it by name, the same 375 validation points) only if it beats it
  # paired by row and seed (Wilcoxon signed-rank over the 15 jobs, one-sided p < 0.05).
  # From the straight start no option passed. From the spiral start (d2d3e26, 3a5b03a) R = 7 in 48
  # updates with decay 0.95 passes (292 against 279 of 300, 7 better, 0 worse, p = 0.008): by
  # the rule it replaced the default for the robust methods, the study's scope
  # (conf/method_optimizer_budget/). The earlier default, R = 15 in 24 updates, is trained here
  # by name (popsize15_decay0.95), the reference the rule compared against.
  samples:
    cmd:
      - >-
        python -m mcexp +task=pih -m method=robust optimizer.popsize=7 budget.updates=48
        budget.patience=48 eval.seed=7 hydra.sweep.dir=results/samples/popsize7_decay0.95/pih
      - >-
        python -m mcexp +task=mmpih -m method=robust optimizer.popsize=7 budget.updates=48
        budget.patience=48 eval.seed=7 hydra.sweep.dir=results/samples/popsize7_decay0.95/mmpih
      - >-
        python -m mcexp +task=pih -m method=robust optimizer.popsize=7
        optimizer.covariance_decay=0.975 budget.updates=48 budget.patience=48 eval.seed=7
        hydra.sweep.dir=results/samples/popsize7_decay0.975/pih
      - >-
        python -m mcexp +task=mmpih -m method=robust optimizer.popsize=7
        optimizer.covariance_decay=0.975 budget.updates=48 budget.patience=48 eval.seed=7
        hydra.sweep.dir=results/samples/popsize7_decay0.975/mmpih
      - >-
        python -m mcexp +task=pih -m method=robust optimizer.popsize=3
        optimizer.covariance_decay=0.9875 budget.updates=96 budget.patience=96 eval.seed=7
        hydra.sweep.dir=results/samples/popsize3_decay0.9875/pih
      - >-
        python -m mcexp +task=mmpih -m method=robust optimizer.popsize=3
        optimizer.covariance_decay=0.9875 budget.updates=96 budget.patience=96 eval.seed=7
        hydra.sweep.dir=results/samples/popsize3_decay0.9875/mmpih
      - >-
        python -m mcexp +task=pih -m method=robust optimizer.popsize=15 budget.updates=24
        budget.patience=24 eval.seed=7 hydra.sweep.dir=results/samples/popsize15_decay0.95/pih
      - >-
        python -m mcexp +task=mmpih -m method=robust optimizer.popsize=15 budget.updates=24
        budget.patience=24 eval.seed=7 hydra.sweep.dir=results/samples/popsize15_decay0.95/mmpih
      - >-
        mcexp validation results/samples/popsize15_decay0.95/pih
        results/samples/popsize15_decay0.95/mmpih --method robust
        --out results/samples/popsize15_decay0.95/validation
      - >-
        mcexp validation results/samples/popsize7_decay0.95/pih
        results/samples/popsize7_decay0.95/mmpih --method robust
        --out results/samples/popsize7_decay0.95/validation
      - >-
        mcexp validation results/samples/popsize7_decay0.975/pih
        results/samples/popsize7_decay0.975/mmpih --method robust
        --out results/samples/popsize7_decay0.975/validation
      - >-
        mcexp validation results/samples/popsize3_decay0.9875/pih
        results/samples/popsize3_decay0.9875/mmpih --method robust
        --out results/samples/popsize3_decay0.9875/validation
    deps:
      - mcexp
      - conf
    outs:
      - results/samples:
          cache: false
  # The start policy at the default budget (not part of the book's pipeline: `make study`):
  # every Table I robust job trained from the straight insertion (Θ = 0, method.start=straight)
  # instead of the default's start, the spiral search's set points projected onto the DMP
  # (mcexp.experiment.job.start_weights), with the default's 7,680 training rollouts. Judged on
  # each seed's validation poses only (mcexp validation); the held-out trials are eval.seed=7's,
  # never Table I's. The rule, set before its first run (the samples stage's,
  # mcexp.analysis.samples.verdicts), when the straight start was the default and this stage
  # trained the spiral start (commit 3ccd512, results/start/spiral): the other start replaces
  # the default only if it beats it paired by row and seed (Wilcoxon signed-rank over the 15
  # jobs' validation successes after the last update, one-sided p < 0.05). The spiral start
  # did (279 against 252 of 300, 9:2:4, p = 0.0078) and became the default. A probe on pih
  # 0.128's three seeds (their validation poses) preceded the rule.
  start:
    cmd:
      - >-
        python -m mcexp +task=pih -m method=robust method.start=straight eval.seed=7
        hydra.sweep.dir=results/start/straight/pih
      - >-
        python -m mcexp +task=mmpih -m method=robust method.start=straight eval.seed=7
        hydra.sweep.dir=results/start/straight/mmpih
      - >-
        mcexp validation results/start/straight/pih results/start/straight/mmpih --method robust
        --out results/start/straight/validation
    deps:
      - mcexp
      - conf
    outs:
      - results/start:
          cache: false
  friction:
    cmd: python -m mcexp +experiment=friction -m hydra.sweep.dir=results/friction
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    params:
      - conf/experiment/friction.yaml:
    outs:
      - results/friction:
          cache: false
  stability:
    cmd: python -m mcexp +experiment=stability -m hydra.sweep.dir=results/stability
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    params:
      - conf/experiment/stability.yaml:
      - conf/task/thin.yaml:
    outs:
      - results/stability:
          cache: false
  sensitivity:
    cmd:
      - mcexp sensitivity --out results/sensitivity
      - python -m mcexp +experiment=sensitivity -m hydra.sweep.dir=results/sensitivity/trained
      - >-
        python -m mcexp +experiment=sensitivity_theta -m
        hydra.sweep.dir=results/sensitivity/trained_theta
      - >-
        mcexp sensitivity --out results/sensitivity
        --trained results/sensitivity/trained results/sensitivity/trained_theta
    deps:
      - mcexp
      - conf
    params:
      - conf/experiment/sensitivity.yaml:
      - conf/experiment/sensitivity_theta.yaml:
      - conf/task/pih.yaml:
    outs:
      - results/sensitivity:
          cache: false
  # CMA-ES on the two hardware rows of Table I (chamfer 0.128; robust, seed 0): the other
  # optimiser's learning curves for the convergence study.
  cmaes:
    cmd:
      - >-
        python -m mcexp +task=pih optimizer=cmaes study=convergence -m method=robust seed=0
        task.chamfer_ratio=0.128 hydra.sweep.dir=results/cmaes/pih
      - >-
        python -m mcexp +task=mmpih optimizer=cmaes study=convergence -m method=robust seed=0
        task.chamfer_ratio=0.128 hydra.sweep.dir=results/cmaes/mmpih
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/cmaes:
          cache: false
  # The reinforcement-learning baseline (method=ppo; the rl extra) on Table I's rows and seeds
  # at the robust DMP's physics-step budget (rl.budget=1): the same held-out trials.
  pih_rl:
    cmd: >-
      python -m mcexp +task=pih method=ppo study=baselines -m
      task.chamfer_ratio=0.385,0.256,0.128 seed=0,1,2 hydra.sweep.dir=results/pih_rl
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_rl:
          cache: false
  mmpih_rl:
    cmd: >-
      python -m mcexp +task=mmpih method=ppo study=baselines -m
      task.chamfer_ratio=0.192,0.128 seed=0,1,2 hydra.sweep.dir=results/mmpih_rl
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_rl:
          cache: false
  # PPO trained in the proxy world (world=proxy: each episode's physics drawn from the proxy's
  # ranges, as robust_dr's scenarios are), tested on the same trials in sim and in the proxy.
  pih_rl_proxy:
    cmd: >-
      python -m mcexp +task=pih method=ppo study=baselines world=proxy -m
      task.chamfer_ratio=0.385,0.256,0.128 seed=0,1,2 hydra.sweep.dir=results/pih_rl_proxy
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_rl_proxy:
          cache: false
  mmpih_rl_proxy:
    cmd: >-
      python -m mcexp +task=mmpih method=ppo study=baselines world=proxy -m
      task.chamfer_ratio=0.192,0.128 seed=0,1,2 hydra.sweep.dir=results/mmpih_rl_proxy
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_rl_proxy:
          cache: false
  # PPO under the paper's literal cost (cost=paper: Eq. Phiz as its terminal reward, the
  # robust DMP's pih_paper and mmpih_paper twins), at the same budget and on the same trials:
  # the literal cost's row among the baselines.
  pih_rl_paper:
    cmd: >-
      python -m mcexp +task=pih method=ppo study=baselines cost=paper -m
      task.chamfer_ratio=0.385,0.256,0.128 seed=0,1,2 hydra.sweep.dir=results/pih_rl_paper
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_rl_paper:
          cache: false
  mmpih_rl_paper:
    cmd: >-
      python -m mcexp +task=mmpih method=ppo study=baselines cost=paper -m
      task.chamfer_ratio=0.192,0.128 seed=0,1,2 hydra.sweep.dir=results/mmpih_rl_paper
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_rl_paper:
          cache: false
  # PPO at ten times the DMP's budget (rl.budget=10): the three pih rows with seeds 0, 1 and 2,
  # about 2 to 2.5 h a job on a 2-core VM (pih 0.128's seed 1 on an AVX-512 processor, the other
  # eight on the AMD EPYC one that made the 1x jobs: PyTorch is not pinned); mmpih's below.
  pih_rl_x10:
    cmd: >-
      python -m mcexp +task=pih method=ppo study=baselines rl.budget=10 -m
      task.chamfer_ratio=0.128,0.256,0.385 seed=0,1,2 hydra.sweep.dir=results/pih_rl_x10
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_rl_x10:
          cache: false
  # mmpih at ten times the budget: both rows, 0.128 and 0.192, seeds 0, 1 and 2 each, about 2.5 h
  # a job two side by side on the AMD EPYC VM (a job already finished is skipped on a rerun).
  mmpih_rl_x10:
    cmd: >-
      python -m mcexp +task=mmpih method=ppo study=baselines rl.budget=10 -m
      task.chamfer_ratio=0.128,0.192 seed=0,1,2 hydra.sweep.dir=results/mmpih_rl_x10
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_rl_x10:
          cache: false
  # PPO at the setting that meets the bench's target (mcexp bench --ppo: f/g <= 3 on the 2-core
  # VM): 128 environments of 16 steps, one epoch of one 2048-sample minibatch an iteration, at
  # the DMP's budget on every Table I row with seeds 0, 1 and 2. Compared with the defaults'
  # pih_rl and mmpih_rl on their validation poses by the rule stated in book/performance.md
  # (mcexp compare results/pih_rl results/pih_rl_light).
  pih_rl_light:
    cmd: >-
      python -m mcexp +task=pih method=ppo study=baselines rl.n_envs=128 rl.n_steps=16
      rl.batch_size=2048 rl.n_epochs=1 -m task.chamfer_ratio=0.385,0.256,0.128 seed=0,1,2
      hydra.sweep.dir=results/pih_rl_light
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_rl_light:
          cache: false
  mmpih_rl_light:
    cmd: >-
      python -m mcexp +task=mmpih method=ppo study=baselines rl.n_envs=128 rl.n_steps=16
      rl.batch_size=2048 rl.n_epochs=1 -m task.chamfer_ratio=0.192,0.128 seed=0,1,2
      hydra.sweep.dir=results/mmpih_rl_light
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_rl_light:
          cache: false
  # PPO acting at 10 Hz (each action held for 10 of the policy's 10 ms intervals), 32
  # environments of 64 steps (the defaults' 2048 policy steps an iteration, minibatches of 256,
  # 10 epochs), the defaults' discount per second (0.995 per 10 ms = 0.951 per 100 ms), at the
  # DMP's budget on every Table I row with seeds 0, 1 and 2: the setting that meets the bench's
  # target (mcexp bench --ppo rl.hold=10 rl.n_envs=32 rl.n_steps=64: f/g <= 3 on the 2-core VM).
  # Compared with the defaults' pih_rl and mmpih_rl on their validation poses by the rule
  # stated in book/performance.md (mcexp compare results/pih_rl results/pih_rl_held); read by
  # baselines and validation as the ppo ×1 (10 Hz) row.
  pih_rl_held:
    cmd: >-
      python -m mcexp +task=pih method=ppo study=baselines rl.hold=10 rl.n_envs=32 rl.n_steps=64
      rl.gamma=0.951 -m task.chamfer_ratio=0.385,0.256,0.128 seed=0,1,2
      hydra.sweep.dir=results/pih_rl_held
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_rl_held:
          cache: false
  mmpih_rl_held:
    cmd: >-
      python -m mcexp +task=mmpih method=ppo study=baselines rl.hold=10 rl.n_envs=32
      rl.n_steps=64 rl.gamma=0.951 -m task.chamfer_ratio=0.192,0.128 seed=0,1,2
      hydra.sweep.dir=results/mmpih_rl_held
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_rl_held:
          cache: false
  # An ablation of the held setting, run after its test trials were seen and choosing nothing:
  # rl.hold=10 alone (the defaults' 8 environments of 256 steps and discount per step, 0.995
  # per 100 ms), at the DMP's budget on every Table I row with seeds 0, 1 and 2, outside the
  # book's pipeline: does the held setting's change against the defaults (ahead on mmpih,
  # behind on pih) go with the hold, or with the 32 environments and the discount per second?
  # (mcexp compare results/pih_rl_held results/pih_rl_hold10, and against results/pih_rl.)
  pih_rl_hold10:
    cmd: >-
      python -m mcexp +task=pih method=ppo study=baselines rl.hold=10 -m
      task.chamfer_ratio=0.385,0.256,0.128 seed=0,1,2 hydra.sweep.dir=results/pih_rl_hold10
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/pih_rl_hold10:
          cache: false
  mmpih_rl_hold10:
    cmd: >-
      python -m mcexp +task=mmpih method=ppo study=baselines rl.hold=10 -m
      task.chamfer_ratio=0.192,0.128 seed=0,1,2 hydra.sweep.dir=results/mmpih_rl_hold10
    deps:
      - mcexp/__init__.py
      - mcexp/__main__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - conf
    outs:
      - results/mmpih_rl_hold10:
          cache: false
  # Rollouts to convergence: every Table I and CMA-ES job's learning curve over rollouts, and
  # what each stopping rule would have spent and kept (mcexp convergence).
  convergence:
    cmd: >-
      mcexp convergence results/pih results/mmpih results/cmaes
      --out results/convergence
    deps:
      - mcexp/__init__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - mcexp/analysis
      - mcexp/studies
      - results/pih
      - results/mmpih
      - results/cmaes
    outs:
      - results/convergence:
          cache: false
  # Every method beside the robust DMP on Table I's rows, on the same held-out trials: successes,
  # exact McNemar tests against the robust DMP, physics steps and wall time per job, the paper's
  # numbers; and how early the pads' measurements tell the failing trials (mcexp baselines).
  # The training-free (results/*_baselines), reinforcement-learning (results/*_rl*) and
  # literal-cost (results/*_paper) sweeps join the command and the deps where their stages exist.
  baselines:
    cmd: >-
      mcexp baselines results/pih results/mmpih results/pih_dr results/mmpih_dr results/cmaes
      results/pih_baselines results/mmpih_baselines results/pih_rl results/mmpih_rl
      results/pih_rl_proxy results/mmpih_rl_proxy results/pih_paper results/mmpih_paper
      results/pih_rl_paper results/mmpih_rl_paper results/pih_rl_x10 results/mmpih_rl_x10
      results/pih_rl_held results/mmpih_rl_held --out results/baselines
    deps:
      - mcexp/__init__.py
      - mcexp/cli.py
      - mcexp/core
      - mcexp/experiment
      - mcexp/analysis
      - results/pih
      - results/mmpih
      - results/pih_dr
      - results/mmpih_dr
      - results/cmaes
      - results/pih_baselines
      - results/mmpih_baselines
      - results/pih_rl
      - results/mmpih_rl
      - results/pih_rl_proxy
      - results/mmpih_rl_proxy
      - results/pih_paper
      - results/mmpih_paper
      - results/pih_rl_paper
      - results/mmpih_rl_paper
      - results/pih_rl_x10
      - results/mmpih_rl_x10
      - results/pih_rl_held
      - results/mmpih_rl_held
    outs:
      - results/baselines:
          cache: false
  # Learning curves as success on each seed's fixed validation poses against the physics steps
  # simulated: every update's incumbent of the robust PI-BB and CMA-ES jobs replayed (mcexp
  # validation) and PPO's curves as its jobs recorded them.
  validation:
    cmd: >-
      mcexp validation results/pih results/mmpih results/cmaes results/pih_rl results/mmpih_rl
      results/pih_rl_proxy results/mmpih_rl_proxy results/pih_rl_x10 results/mmpih_rl_x10
      results/pih_rl_held results/mmpih_rl_held --method robust --method ppo
      --out results/validation
    deps:
      - mcexp/__init__.py
      - mcexp/cli.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - mcexp/analysis
      - mcexp/studies
      - results/pih
      - results/mmpih
      - results/cmaes
      - results/pih_rl
      - results/mmpih_rl
      - results/pih_rl_proxy
      - results/mmpih_rl_proxy
      - results/pih_rl_x10
      - results/mmpih_rl_x10
      - results/pih_rl_held
      - results/mmpih_rl_held
    outs:
      - results/validation:
          cache: false
  # PPO's policies acting as they trained (their own exploration noise) and as they are tested
  # (the mean action) on the validation poses: each episode's cost by term (mcexp exploration).
  exploration:
    cmd: >-
      mcexp exploration results/pih_rl results/mmpih_rl results/pih_rl_x10 results/mmpih_rl_x10
      --out results/exploration
    deps:
      - mcexp/__init__.py
      - mcexp/cli.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - mcexp/analysis
      - mcexp/studies
      - results/pih_rl
      - results/mmpih_rl
      - results/pih_rl_x10
      - results/mmpih_rl_x10
    outs:
      - results/exploration:
          cache: false
  # The terminal cost: every candidate form on the validation poses of Table I's robust jobs
  # under both costs, the default-choice rule, the decomposition per outcome and the basin.
  terminal:
    cmd: >-
      mcexp terminal results/pih results/mmpih results/pih_paper results/mmpih_paper
      --out results/terminal
    deps:
      - mcexp/__init__.py
      - mcexp/cli.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - mcexp/analysis
      - mcexp/studies
      - results/pih
      - results/mmpih
      - results/pih_paper
      - results/mmpih_paper
    outs:
      - results/terminal:
          cache: false
  # The physics timestep: every Table I policy and random DMPs on paired trials at 0.5 ms
  # (the reference) and at 1, 2, 2.5, 3.3 and 5 ms (mcexp fidelity).
  fidelity:
    cmd: >-
      mcexp fidelity results/pih results/mmpih --out results/fidelity
    deps:
      - mcexp/__init__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - mcexp/analysis
      - mcexp/studies
      - results/pih
      - results/mmpih
    outs:
      - results/fidelity:
          cache: false
  maps:
    cmd: mcexp maps results/pih results/mmpih --out results/maps
    deps:
      - mcexp
      - results/pih
      - results/mmpih
    outs:
      - results/maps:
          cache: false
  # Every Table I and friction policy tested in the proxy world (no training), and each of the
  # proxy's ranges alone at its extremes: the reality-gap rows and the gap sensitivity.
  transfer:
    cmd: >-
      mcexp transfer results/pih results/mmpih results/pih_dr results/mmpih_dr
      results/friction --gaps --out results/transfer
    deps:
      - mcexp/__init__.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - mcexp/analysis
      - mcexp/studies
      - conf/world/proxy.yaml
      - results/pih
      - results/mmpih
      - results/pih_dr
      - results/mmpih_dr
      - results/friction
    outs:
      - results/transfer:
          cache: false
  # Drake, the paper's simulator, beside MuJoCo (the drake extra; mcexp drake): the straight
  # insertion on a grid of entrance offsets and tilts per chamfer (the capture law) and on the
  # calibration's pose trials (a second base deviance), and every Table I, literal-cost and
  # friction policy replayed on its own held-out trials.
  drake:
    cmd: >-
      mcexp drake results/pih results/mmpih results/pih_paper results/mmpih_paper
      results/friction --out results/drake
    deps:
      - mcexp/cli.py
      - mcexp/core
      - mcexp/sim
      - mcexp/experiment
      - mcexp/analysis
      - mcexp/studies
      - conf/calibration.yaml
      - results/pih
      - results/mmpih
      - results/pih_paper
      - results/mmpih_paper
      - results/friction
    outs:
      - results/drake:
          cache: false
  report:
    cmd: >-
      mcexp report results/pih results/mmpih results/pih_dr results/mmpih_dr
      results/pih_entrance results/mmpih_entrance results/friction results/stability
      results/sensitivity --maps results/maps --transfer results/transfer
      --calibration results/calibration --uncalibrated results/pih_uncalibrated
      results/mmpih_uncalibrated --out results/report
    deps:
      - mcexp
      - results/pih
      - results/mmpih
      - results/pih_dr
      - results/mmpih_dr
      - results/transfer
      - results/pih_entrance
      - results/mmpih_entrance
      - results/friction
      - results/stability
      - results/sensitivity
      - results/maps
      - results/calibration
      - results/pih_uncalibrated
      - results/mmpih_uncalibrated
    outs:
      - results/report
  book:
    cmd: make book
    deps:
      - mcexp
      - notebooks
      - book/_config.yml
      - book/_toc.yml
      - book/intro.md
      - book/reproduce.md
      - book/findings.md
      - book/performance.md
      - book/usage.md
      - book/library.md
      - book/add_task.md
      - book/_static/table1_seeds.png
      - book/_static/mcexp.css
      - results/pih
      - results/mmpih
      - results/pih_dr
      - results/mmpih_dr
      - results/transfer
      - results/maps
      - results/fidelity
      - results/convergence
      - results/friction
      - results/stability
      - results/sensitivity
      - results/calibration
      - results/pih_uncalibrated
      - results/mmpih_uncalibrated
      - results/baselines
      - results/validation
      - results/terminal
      - results/pih_paper
      - results/mmpih_paper
      - results/drake
      - results/exploration
      - results/pih_rl
      - results/mmpih_rl
      - results/pih_rl_x10
      - results/mmpih_rl_x10
    outs:
      - book/_build/html
