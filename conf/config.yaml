# mcexp main config. Choose a task with +task=pih (or mmpih, thin); every key can be
# overridden on the command line; -m runs the task's own sweep (its hydra.sweeper.params).
defaults:
  - mcexp_schema
  - physics: calibrated
  - method: robust
  - optimizer: pibb
  - budget: fixed
  # the robust methods' training at the default budget: R = 7 in 48 updates
  # (conf/method_optimizer_budget/, chosen by the samples study; absent for other choices)
  - optional method_optimizer_budget: ${method}_${optimizer}_${budget}
  - policy: dmp
  - cost: tip
  - uncertainty: camera
  - eval: default
  - world: sim
  - override hydra/launcher: local_cores
  - _self_

# seed (0) and study (table1, the report table a job belongs to; experiments set their own)
# are the schema's defaults (mcexp.experiment.config.Config).

hydra:
  callbacks:
    # job names in every log line, a progress bar over the sweep's jobs, summary.csv at the end
    sweep_report:
      _target_: mcexp.experiment.sweeplog.SweepReport
  run:
    dir: outputs/${task.name}/${jobdir:${hydra.job.override_dirname}}
  sweep:
    dir: multirun/${task.name}
    subdir: ${jobdir:${hydra.job.override_dirname}}
  job:
    chdir: false
    config:
      override_dirname:
        kv_sep: "="
        item_sep: ","
        exclude_keys: [task]
