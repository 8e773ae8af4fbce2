# Reinforcement learning (stable-baselines3's PPO) of a residual policy on the Gymnasium
# environment (mcexp.experiment.env), trained under the camera's pose error (and, with
# world=proxy, the proxy's physics, as robust_dr); its settings are the rl group's
# (mcexp.experiment.config.RLConfig; rl.budget=10 for ten times the DMP's physics steps,
# rl.hold=10 to act at 10 Hz, each action held for 10 of the policy's 10 ms intervals).
# Needs the rl extra: pip install -e '.[rl]'.
name: ppo
