# SAC on the same task as configs/ppo.yaml (off-policy; slower per stride on 2 cores: not used for the
# reported experiment).   rhex-gym train --config configs/sac.yaml --seed 0
RHexSLIP-v0:
  n_envs: 16
  n_timesteps: 300000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  train_freq: 16
  gradient_steps: 4
  gamma: 0.97
  tau: 0.02
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
rhex_gym:
  algo: sac
  max_episode_steps: 200
  domain: domain_default.yaml
  condition: perturbed_dr
  env_kwargs:
    target_speed: [0.3, 0.7]
    speed_weight: 2.0
  checkpoint_every: 50000
