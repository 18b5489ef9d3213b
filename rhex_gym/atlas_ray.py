"""``rhex_gym.atlas_ray`` is :mod:`rhex_gym.ray.atlas`, kept as an import path: the same module object
(``sys.modules``), so its functions, the ``module.function`` strings Ray imports by name, patches and
pickled class paths behave the same under either name."""

import sys

import rhex_gym.ray.atlas as _module

sys.modules[__name__] = _module
