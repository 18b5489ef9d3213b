"""The Ray side of rhex-gym (the ``ray`` extra): Tune sweeps over ``rhex-gym train`` (``sweep``), RLlib's
env creator, worker hook and policy (``rllib``), connecting to a cluster (``cluster``), ``atlas --ray``
(``atlas``). Each module imports Ray only inside its functions, so importing them needs no Ray.

Inside this package ``import ray`` is the Ray library (imports are absolute), never this package.
``rhex_gym.sweep``, ``rhex_gym.rllib``, ``rhex_gym.cluster`` and ``rhex_gym.atlas_ray`` are the same
module objects under their earlier names."""
