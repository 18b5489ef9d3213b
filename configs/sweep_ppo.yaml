# Ray Tune sweep over `rhex-gym train` (PPO): 2 learning rates x 2 seeds, tiny trials.
#   rhex-gym sweep --config configs/sweep_ppo.yaml                      # a local Ray sized to this machine
#   rhex-gym sweep --config configs/sweep_ppo.yaml --address HOST:6379  # join a running cluster
#   rhex-gym sweep --config configs/sweep_ppo.yaml --resume             # continue an interrupted sweep
# For a real study raise `timesteps` (configs/ppo.yaml trains 10^6) and widen `search` and `seeds`.
train: ppo.yaml            # the base training config (relative to this file)
out: runs/sweep_ppo        # the Tune experiment folder (results table, plot, trials, their checkpoints)
timesteps: 4096            # per trial: replaces n_timesteps of the base config
checkpoint_every: 1024     # the trial's checkpoint and report interval (timesteps)
seeds: [0, 1]              # every point of the search space is trained once per seed
search:                    # keys of the RHexSLIP-v0 section (or dotted paths such as rhex_gym.env_kwargs.speed_weight)
  learning_rate: {grid: [1.0e-4, 3.0e-4]}
  # gamma: {uniform: [0.95, 0.99]}       # distributions are drawn num_samples times (seeded by search_seed)
  # n_epochs: {choice: [5, 10]}
  # ent_coef: {loguniform: [1.0e-4, 1.0e-2]}
num_samples: 1
search_seed: 0
overrides:                 # fixed changes to the base config, to keep the trials tiny
  RHexSLIP-v0: {n_envs: 8, n_steps: 64, batch_size: 256, n_epochs: 4}
  rhex_gym: {max_episode_steps: 50}
resources: {cpu: 1}        # per trial (the BatchSim and torch use this many threads)
max_failures: 2            # a trial whose process died is retried this often, from its last checkpoint
metric: mean_episode_return
mode: max
