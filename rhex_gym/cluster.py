"""``rhex_gym.cluster`` is :mod:`rhex_gym.ray.cluster`, kept as an import path: the same module object
(``sys.modules``), so its functions, the ``module.function`` strings Ray imports by name, patches and
pickled class paths behave the same under either name."""

import sys

import rhex_gym.ray.cluster as _module

sys.modules[__name__] = _module
