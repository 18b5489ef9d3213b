# PPO as a residual on the linear stride-to-stride controller (control:lqr): the env gets
# clip(lqr(obs) + 0.3 a, -1, 1), so a zero residual is the LQR. Otherwise configs/ppo.yaml.
#   rhex-gym train --config configs/ppo_residual_lqr.yaml --seed 0
RHexSLIP-v0:
  n_envs: 32
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 64
  batch_size: 512
  n_epochs: 5
  gamma: 0.97
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
rhex_gym:
  algo: ppo
  max_episode_steps: 200
  domain: domain_default.yaml
  condition: perturbed_dr
  residual: {base: "control:lqr", scale: 0.3}
  env_kwargs:
    target_speed: [0.3, 0.7]
    speed_weight: 2.0
  checkpoint_every: 100000
  num_threads: 1
