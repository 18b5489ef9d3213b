# PPO stride controller trained on a mixture of conditions with a terminal cost for falls: the first
# experiment toward one learned controller for every condition (issue 26; docs/RL.md, "A mixture of
# conditions"). configs/ppo.yaml's hyperparameters and budget unchanged; what differs:
#   - condition: a list, the 32 robots split 8 / 8 / 8 / 8 among nominal, perturbed (the paper's kicks),
#     perturbed + domain randomisation and rough ground (rhex_gym/rl/mixture.py); doubled kicks (`strong`)
#     are left out of training, to be evaluated as unseen;
#   - fall_cost: 20 subtracted from the reward of a stride that ends its episode by a fall (one value, not
#     searched: about the discounted survival bonus a fall forgoes at gamma 0.97, sum 0.97^t = 33).
# Seeds 0-4:  for s in 0 1 2 3 4; do rhex-gym train --config configs/ppo_mixture.yaml --seed $s \
#               --out runs/ppo_mixture-seed$s; done
# (reset seeds [s, s + 32) in training; rhex-gym evaluate's default seeds 20000-20127 are apart from them)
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
  condition: [nominal, perturbed, perturbed_dr, rough]
  fall_cost: 20.0
  env_kwargs:
    target_speed: [0.3, 0.7]
    speed_weight: 2.0
  checkpoint_every: 100000
  num_threads: 1
