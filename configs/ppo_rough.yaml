# PPO stride controller for RHexSLIP-v0 on rough ground (the `rough` condition of
# configs/domain_default.yaml: random_steps ground drawn per episode, docs/TERRAIN.md): track a commanded
# speed drawn per episode in [0.3, 0.7] m/s. The observation has only what the legs sense of the ground
# (td_ground_change); no terrain sensor. Otherwise configs/ppo.yaml.
#   rhex-gym train --config configs/ppo_rough.yaml --seed 0
RHexSLIP-v0:
  n_envs: 32
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 64            # x 32 envs = 2048 strides per update
  batch_size: 512
  n_epochs: 5
  gamma: 0.97
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}   # activation: SB3's default tanh
rhex_gym:
  algo: ppo
  max_episode_steps: 200
  domain: domain_default.yaml
  condition: rough
  env_kwargs:
    target_speed: [0.3, 0.7]
    speed_weight: 2.0
  checkpoint_every: 100000
  num_threads: 1
