# PPO as a residual on the linear stride-to-stride controller (control:lqr), trained on the mixture of
# conditions with the fall cost: configs/ppo_residual_lqr.yaml's residual (env action
# clip(lqr(obs) + 0.3 a, -1, 1), so a zero residual is the LQR) with configs/ppo_mixture.yaml's
# `condition` list and `fall_cost` (issue 26; docs/RL.md, "One controller for every condition").
# Hyperparameters and budget: configs/ppo.yaml's, unchanged. Seeds 0-4:
#   for s in 0 1 2 3 4; do rhex-gym train --config configs/ppo_residual_mixture.yaml --seed $s \
#       --out runs/res_mixture-seed$s; done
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
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
rhex_gym:
  algo: ppo
  max_episode_steps: 200
  domain: domain_default.yaml
  condition: [nominal, perturbed, perturbed_dr, rough]
  fall_cost: 20.0
  residual: {base: "control:lqr", scale: 0.3}
  env_kwargs:
    target_speed: [0.3, 0.7]
    speed_weight: 2.0
  checkpoint_every: 100000
  num_threads: 1
