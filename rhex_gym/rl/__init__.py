"""RL helpers of rhex-gym: configs (rl-zoo3-style YAML, domain randomisation specs), open-loop policies,
evaluation metrics, checkpoints and the closed-loop stride-map eigenvalues. Nothing here imports
stable_baselines3 at import time (it is the optional ``sb3`` extra)."""
