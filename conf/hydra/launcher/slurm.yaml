# SLURM through submitit: python -m mcexp +task=mmpih -m hydra/launcher=slurm
# hydra.launcher.partition=<yours>. Each job asks for cpus_per_task MuJoCo threads.
defaults:
  - submitit_slurm
timeout_min: 60
cpus_per_task: 4
mem_gb: 4
nodes: 1
tasks_per_node: 1
