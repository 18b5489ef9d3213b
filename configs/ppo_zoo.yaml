# rl-zoo3 hyperparameters exported from configs/ppo.yaml
RHexSLIP-v0:
  n_envs: 32
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  n_steps: 64
  batch_size: 512
  n_epochs: 5
  gamma: 0.97
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
  env_kwargs:
    perturbation_probability: 0.1
    perturbation_speed: 0.4
    perturbation_heading: 0.4
    perturbation_phase: 0.04
    c:
    - 10.0
    - 25.0
    k:
    - 1200.0
    - 1800.0
    mass:
    - 6.3
    - 7.7
    supply_voltage:
    - 22.0
    - 26.0
    lo_rule:
      vertical_force: 0.7
      leg_force: 0.3
    clock_jitter:
    - 0.0
    - 0.02
    target_speed:
    - 0.3
    - 0.7
    speed_weight: 2.0
