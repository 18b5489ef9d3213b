"""Stride-to-stride control on the Poincare map: a gait library over speed and a linear (LQR)
feedback policy scheduled over it, the classical baseline for a learned stride controller.

The work runs in the core (``src/analysis/control.rs``, ``library.rs``): see their doc comments and
docs/STRIDE_CONTROL.md for the action timing (a new gait takes effect at the stride boundary, after the
observed touchdown, and tripod 2 takes it half a period after tripod 1, so the design state is the
touchdown state, the gait in force and the gait before it) and the library's parametrisation (branches
over t_c from Table 3 seeds, the other fields at the seed's values).
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np

from rhex_gym import _rhex
from rhex_gym.envs import spaces as rspaces

LIBRARY_SEEDS = ("slow_walking", "jogging")
# The t_c range the branches are followed over, s: inside the env's default action bounds (0.2-1.0 s).
LIBRARY_T_RANGE = (0.25, 1.0)
# LQR weights. State: deviations of (v, delta, tau, p_rel) of one STATE_SCALE unit (0.1 m/s, 0.1 rad,
# 0.01 s, 0.01 m) cost one unit each. Input: a deviation of one GAIT_SCALE unit of each field (0.1 s,
# 0.1, 0.1 rad, 0.1 rad, 10 V/rad, 0.5 V s/rad) from u* costs R_WEIGHT, and the same deviation of the
# gait in force (the augmented state's other half) Q_GAIT_WEIGHT. Without the latter, oscillating gait
# sequences that the touchdown state does not see go undamped (the closed loop is then slower than the
# open loop). The gait before the one in force (the state's third part) carries no weight of its own: it
# is the gait in force one stride later. The scales and the feedback's saturation Z_LIMIT are the core's.
_CONSTANTS = _rhex.control_constants()
STATE_SCALE = tuple(_CONSTANTS["state_scale"])
GAIT_SCALE = tuple(_CONSTANTS["gait_scale"])
Z_LIMIT = float(_CONSTANTS["z_limit"])
Q_SCALES = STATE_SCALE
Q_GAIT_WEIGHT = 1.0
R_WEIGHT = 1.0

_OBS = list(rspaces.BatchSim.obs_names)
_X_COLS = [_OBS.index(n) for n in ("td_speed", "td_heading", "td_phase", "td_other_foot")]
_DOUBLE = _OBS.index("td_double_stance")
_U_COLS = [_OBS.index(n) for n in rspaces.ACTION_NAMES]
_PREV_COLS = [_OBS.index(f"prev_{n}") for n in rspaces.ACTION_NAMES]
_TARGET = _OBS.index("target_speed")


def parse_speeds(text: str) -> list[float]:
    """``lo:hi:n`` (n evenly spaced speeds) or a comma-separated list, m/s."""
    try:
        if ":" in text:
            lo, hi, n = text.split(":")
            return [float(v) for v in np.linspace(float(lo), float(hi), int(n))]
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise _rhex.ConfigError(f"speeds {text!r} must be lo:hi:n (e.g. 0.3:1.2:19) or a list like 0.4,0.6") from None


def library(
    speeds: Sequence[float],
    config=None,
    seeds: Sequence[str] = LIBRARY_SEEDS,
    t_range: tuple[float, float] = LIBRARY_T_RANGE,
) -> dict:
    """Branches of period-1 gaits and the library entry at each speed (``rhex-gym library --json``)."""
    return json.loads(
        _rhex.gait_library_json([float(v) for v in speeds], list(seeds), float(t_range[0]), float(t_range[1]), config)
    )


def linear_design(
    x: Sequence[float],
    gait: Sequence[float],
    q_scales: Sequence[float] = Q_SCALES,
    r_weight: float = R_WEIGHT,
    q_gait: float = Q_GAIT_WEIGHT,
    config=None,
    basin: bool = True,
) -> dict:
    """A, B_prev, B, controllability, the LQR gain K, the predicted closed loop and (with ``basin``) the
    basins along the paper's combined kick at one gait."""
    n = len(x)
    q = [1.0 / s**2 for s in q_scales[:n]] + [float(q_gait)] * 6
    return json.loads(
        _rhex.linear_design_json(
            [float(v) for v in x], [float(v) for v in gait], q, [float(r_weight)] * 6, config, bool(basin)
        )
    )


# The Table 3 gaits at which ``pitching_designs`` designs by default (the continuation over speed is
# ``pitching_library``).
PITCHING_GAITS = ("slow_walking", "medium_walking", "jogging", "running")


def pitching_designs(
    config,
    gaits: Sequence[str] = PITCHING_GAITS,
    q: Sequence[float] | None = None,
    r: Sequence[float] | None = None,
    kicks: bool = True,
) -> dict:
    """The linear design at each preset's period-1 gait under the config's pitching body
    (``[plant] body = "pitching"``; ``src/pitching/control.rs``, schema ``rhex-gym.library.pitching/1``): A,
    B_prev2, B_prev, B, controllability, the LQR gain K, the closed and open loop's eigenvalues and (``kicks``)
    runs of the nonlinear plant from small kicks under both loops. ``q`` and ``r`` default to the point
    model's weights on the pitching section (``pitching::control::default_weights``); given, they must fit each
    gait's section. The continuation over speed is :func:`pitching_library`."""
    return json.loads(
        _rhex.pitching_control_json(
            list(gaits),
            config,
            None if q is None else [float(v) for v in q],
            None if r is None else [float(v) for v in r],
            bool(kicks),
        )
    )


def pitching_library(
    speeds: Sequence[float],
    config,
    seeds: Sequence[str] = PITCHING_GAITS,
    t_range: tuple[float, float] = LIBRARY_T_RANGE,
    design: bool = True,
) -> dict:
    """The gait library over speed under the config's pitching body (``src/pitching/library.rs``, schema
    ``rhex-gym.library.pitching.speeds/1``): from each seed's period-1 pitching gait a branch continued in t_c
    (the other gait fields the seed's; Newton from the previous gait, the seed's stance pattern held), and at
    each target speed the best bracketing branch gait (stable first, then the smallest largest |eigenvalue|),
    with ``design`` the linear design there (default weights, no kick runs)."""
    return json.loads(
        _rhex.pitching_library_json(
            [float(v) for v in speeds], list(seeds), float(t_range[0]), float(t_range[1]), config, bool(design)
        )
    )


class LinearStridePolicy:
    """u_k = u*(v) - K(v) sat(z_k), z_k = [x_k - x*(v); u_{k-1} - u*(v); u_{k-2} - u*(v)], with (x*, u*, K)
    scheduled over the library by the episode's target speed (the nearest library speed), each entry of z clipped to
    ``Z_LIMIT`` of its scale (linear within it) and u clipped to the action bounds: the core's law
    (``src/analysis/control.rs::feedback``, through ``_rhex.stride_feedback``), which its closed-loop
    and basin analysis apply too.

    ``x_k`` is the touchdown state of the observation (``td_speed``, ``td_heading``, ``td_phase`` and, for
    a gait with tripod 2 in stance at touchdown, ``td_other_foot``); ``u_{k-1}`` is the gait in force
    (``t_c`` ... ``k_d``) and ``u_{k-2}`` the one before it (``prev_t_c`` ... ``prev_k_d``), on which
    tripod 2's sweep at the touchdown runs. A callable ``obs (N, len(obs_names)) -> actions (N, 6)`` like
    the other baselines, with ``predict`` as in SB3.
    """

    open_loop = False

    def __init__(
        self,
        doc: dict,
        q_scales=Q_SCALES,
        r_weight: float = R_WEIGHT,
        q_gait: float = Q_GAIT_WEIGHT,
        bounds=None,
        config=None,
        name: str = "lqr",
    ):
        self.name = name
        self.bounds = rspaces.action_bounds(bounds)
        self.designs = []
        for e in doc["entries"]:
            p = e.get("point")
            if not e["found"] or not p["stable"]:
                continue
            # The policy needs the gain only: no basins (they cost a few hundred strides a speed).
            d = linear_design(p["x"], p["gait"], q_scales, r_weight, q_gait, config, basin=False)
            self.designs.append(
                {
                    "speed": e["target_speed"],
                    "x": np.array(p["x"]),
                    "u": np.array(p["gait"]),
                    "K": d["K"],
                    "closed_loop": d["closed_loop"],
                    "open_loop": d["open_loop"],
                    "branch": e["branch"],
                }
            )
        if not self.designs:
            raise _rhex.ConfigError("LinearStridePolicy: the library has no stable gait at any of its speeds")
        self.speeds = np.array([d["speed"] for d in self.designs])

    @classmethod
    def build(cls, speeds: Sequence[float], config=None, **kw) -> LinearStridePolicy:
        return cls(library(speeds, config), config=config, **kw)

    def design_for(self, target: float) -> dict:
        return self.designs[int(np.argmin(np.abs(self.speeds - target)))]

    def physical(self, obs: np.ndarray) -> np.ndarray:
        """The physical gaits (N, 6) the policy commands."""
        obs = np.asarray(obs, dtype=np.float64)
        out = np.empty((len(obs), 6))
        for i, o in enumerate(obs):
            d = self.design_for(o[_TARGET])
            n = len(d["x"])
            if (n == 4) != (o[_DOUBLE] > 0.5):
                # Tripod 2's contact at this touchdown differs from the design's: the linearisation does
                # not describe this state, so this stride gets the library gait alone.
                out[i] = d["u"]
                continue
            z = np.concatenate([o[_X_COLS[:n]] - d["x"], o[_U_COLS] - d["u"], o[_PREV_COLS] - d["u"]])
            out[i] = _rhex.stride_feedback(d["u"].tolist(), d["K"], z.tolist())
        return np.clip(out, self.bounds[0], self.bounds[1])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return rspaces.physical_to_action(self.physical(obs), self.bounds).astype(np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        o = np.atleast_2d(np.asarray(obs))
        a = self(o)
        return (a if np.ndim(obs) > 1 else a[0]), None


class OpenLoopLibraryPolicy(LinearStridePolicy):
    """The library gait for the target speed held open loop (K = 0): the linear controller's feed-forward."""

    open_loop = True

    def physical(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        out = np.stack([self.design_for(o[_TARGET])["u"] for o in obs])
        return np.clip(out, self.bounds[0], self.bounds[1])
