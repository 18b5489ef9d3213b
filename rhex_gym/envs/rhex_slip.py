"""RHexSLIP-v0: one RHex-SLIP robot (Seipel, Lin & Holmes) as a Gymnasium environment, one stride per step."""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from rhex_gym._rhex import ActionError, BatchSim, ConfigError
from rhex_gym.envs import inputs
from rhex_gym.envs import spaces as rspaces
from rhex_gym.envs.front import EnvFront, check_render_body
from rhex_gym.envs.render import Frames, RobotRenderer, Window, pose_from_state, render_size, stride_rate
from rhex_gym.envs.settings import (  # noqa: F401 - re-exported, their first home
    CORE_MAX_STRIDES,
    DOMAIN_KEYS,
    TASK_KWARGS,
    build_sim,
    check_task_changes,
    domain_override,
    leg_length,
    task_dict,
)

_INFO_ROWS: tuple[str, ...] = tuple(BatchSim.info_rows)  # the rows of BatchSim.step_table's info


def env_settings(**kwargs: Any) -> dict[str, Any]:
    """All constructor kwargs of :class:`RHexSLIPEnv` with defaults filled in (unknown names raise
    ``TypeError``). The vector envs take the same kwargs through this, so defaults live in one place."""
    sig = inspect.signature(RHexSLIPEnv.__init__)
    bound = sig.bind(None, **kwargs)
    bound.apply_defaults()
    out = dict(bound.arguments)
    out.pop("self")
    return out


class RHexSLIPEnv(EnvFront, gym.Env):
    r"""
    ## Description
    The sagittal-plane RHex-SLIP model of Seipel, Lin & Holmes ("RHex-SLIP: A Model of the Robotic
    Hexapod RHex in the Sagittal Plane"): a point mass carried by two tripods, each a damped radial spring
    leg driven at the hip by a DC motor that a PD loop servos to a periodic clock (RHex's "Buehler
    clock"). The agent picks the clock and PD gains of each stride and is rewarded for running at a target
    speed, steadily and cheaply. The physics (located contact events, 1 kHz control, eq. 9's saturation)
    runs in a Rust core; docs/MODEL.md fixes every convention.

    **One step is one stride**, from a stride boundary (the end of tripod 1's slow sweep) to the next, so a
    step lasts about one clock period `t_c` of simulated time.

    ## Action Space
    The action space is a `Box(-1, 1, (6,), float32)`. Each entry is mapped affinely onto a physical clock
    or gain parameter within `action_bounds` (-1 is the lower bound, +1 the upper one). Entries outside
    [-1, 1] are **clipped** to it; NaN or inf raises `rhex_gym.ActionError`. Each tripod takes the new
    parameters at the start of its next recirculation.

    | Num | Action                                 | Default physical range | Name    | Unit    |
    |-----|----------------------------------------|------------------------|---------|---------|
    | 0   | clock period                           | [0.2, 1.0]             | `t_c`   | s       |
    | 1   | duty factor (slow sweep time / period) | [0.2, 0.8]             | `duty`  | 1       |
    | 2   | slow sweep angle                       | [0.3, 1.2]             | `phi_s` | rad     |
    | 3   | slow sweep centre (offset)             | [-0.4, 0.4]            | `phi_o` | rad     |
    | 4   | PD proportional gain                   | [5, 60]                | `k_p`   | V/rad   |
    | 5   | PD derivative gain                     | [0.1, 2.5]             | `k_d`   | V s/rad |

    The defaults cover Table 3's gaits (`rhex_gym.presets()`) with margin. `env.physical_to_action(g)`
    gives the action of a physical gait (a preset name such as `"jogging"`, a dict with the six names, or
    an array) and `env.action_to_physical(a)` the reverse; `rhex_gym.physical_to_action` and
    `rhex_gym.action_to_physical` take the bounds as an argument.

    ## Observation Space
    The observation is a `Box(low, high, (30,), float32)` built from tripod 1's last touchdown (the
    stride map's section), the state at the stride boundary, the gait in force and the one before it
    (`env.obs_names`):

    | Num | Name                | Observation                                             | Min     | Max    | Unit    |
    |-----|---------------------|---------------------------------------------------------|---------|--------|---------|
    | 0   | `td_speed`          | COM speed at tripod 1's last touchdown                  | 0       | V      | m/s     |
    | 1   | `td_heading`        | heading of the COM velocity there, atan2(vz, vy)        | -pi-1.5 | pi+1.5 | rad     |
    | 2   | `td_phase`          | touchdown time minus the start of tripod 1's slow sweep | -T-1    | T+1    | s       |
    | 3   | `td_height`         | COM height at that touchdown above the foothold         | 0       | zeta_0 | m       |
    | 4   | `td_other_foot`     | tripod 2's foot minus the COM there (0 if in flight)    | -F      | F      | m       |
    | 5   | `td_double_stance`  | tripod 2 in stance at that touchdown (0/1)              | 0       | 1      | 1       |
    | 6   | `vy`                | forward COM velocity at the stride boundary             | -V      | V      | m/s     |
    | 7   | `vz`                | vertical COM velocity at the stride boundary            | -V      | V      | m/s     |
    | 8   | `z`                 | COM height at the boundary above tripod 1's foothold    | -zeta_0 | H      | m       |
    | 9   | `stance_1`          | tripod 1 in stance (0/1)                                | 0       | 1      | 1       |
    | 10  | `stance_2`          | tripod 2 in stance (0/1)                                | 0       | 1      | 1       |
    | 11  | `foot_1`            | tripod 1's foot minus the COM, forward (0 in flight)    | -F      | F      | m       |
    | 12  | `foot_2`            | tripod 2's foot minus the COM, forward (0 in flight)    | -F      | F      | m       |
    | 13  | `stride_mean_speed` | mean forward speed over the stride                      | -V      | V      | m/s     |
    | 14  | `stride_duration`   | stride duration                                         | 0       | 10 T   | s       |
    | 15  | `t_c`               | clock period in force (after clock jitter, if any)      | 0.4 lo  | T      | s       |
    | 16  | `duty`              | duty factor in force                                    | lo      | hi     | 1       |
    | 17  | `phi_s`             | slow sweep angle in force                               | lo      | hi     | rad     |
    | 18  | `phi_o`             | slow sweep offset in force                              | lo      | hi     | rad     |
    | 19  | `k_p`               | PD proportional gain in force                           | lo      | hi     | V/rad   |
    | 20  | `k_d`               | PD derivative gain in force                             | lo      | hi     | V s/rad |
    | 21  | `target_speed`      | target speed of the episode                             | 0       | 10     | m/s     |
    | 22  | `td_ground_change`  | ground at tripod 1's foothold minus at its previous one | -2 G    | 2 G    | m       |
    | 23  | `ground_ahead`      | ground at the predicted next foothold minus the last (e)| -2 G    | 2 G    | m       |
    | 24  | `prev_t_c`          | clock period in force one stride earlier (p)            | 0.4 lo  | T      | s       |
    | 25  | `prev_duty`         | duty factor in force one stride earlier                 | lo      | hi     | 1       |
    | 26  | `prev_phi_s`        | slow sweep angle in force one stride earlier            | lo      | hi     | rad     |
    | 27  | `prev_phi_o`        | slow sweep offset in force one stride earlier           | lo      | hi     | rad     |
    | 28  | `prev_k_p`          | PD proportional gain in force one stride earlier        | lo      | hi     | V/rad   |
    | 29  | `prev_k_d`          | PD derivative gain in force one stride earlier          | lo      | hi     | V s/rad |

    `zeta_0` is the rest leg length (0.17 m by default); `lo`, `hi` are the action bounds widened to
    include Table 3's gaits (after reset the gait in force is the warm-up preset); `T = 1.6 t_c,hi` is the
    longest period clock jitter can give. These bounds hold by construction for every task and reset
    option the core accepts (a perturbation turns the heading by up to 1.5 rad and shifts the clock by up
    to 1 s), so the space never changes. Speeds, heights and foot offsets have no such bound; they get
    limits far outside RHex's physics (`V` = 20 m/s, `H` = 25 m, `F` = 3 `zeta_0`: RHex's fastest gait
    runs 1.5 m/s) and the observation is clipped to them, so only a diverging state can reach one.
    Heights are measured from tripod 1's last foothold (on flat ground, from the ground); `G` = 0.17 m
    bounds any ground height. (e) The observation has only what the robot's legs sense (the foothold's
    height change, from the leg's angle and length at touchdown); `ground_ahead` needs a terrain sensor
    and is 0 unless `terrain_sensor=True`. `info` has both absolute heights (`td_ground`, `next_ground`).

    Under the pitching body (`config` with `[plant] body = "pitching"`, docs/PITCHING.md) the observation
    has 32 entries: these 30 (each tripod's foot and touchdown are its middle leg's), then `pitch` (30,
    rad, in [-pi, pi]) and `pitch_rate` (31, rad/s, in [-100, 100]) at tripod 1's last touchdown.

    ## Rewards
    The reward of a stride is the sum of four terms, each returned in `info`:

    - `reward_speed` $= -w_{speed} |\bar v - v^*|$: the stride's mean forward speed against the episode's
      target speed (`speed_weight`, default 1).
    - `reward_stability` $= -w_{stab} \min(10, |\Delta v| + |\Delta\delta| + |\Delta\tau| / t_c)$: the
      change of the unperturbed touchdown state (speed, heading, phase in periods) from the previous
      stride; a gait on a period-1 limit cycle scores 0 (`stability_weight`, default 0.5).
    - `reward_energy` $= -w_{energy} \max(0, CoT)$: the stride's cost of transport, electrical energy over
      $m g$ times distance (`energy_weight`, default 0.05).
    - `reward_survive`: `survive_bonus` (default 1) for every stride that does not terminate.

    ## Starting State
    Reset draws the domain parameters (see Arguments), the target speed and a starting touchdown of
    tripod 1 (speed `initial_speed`, heading `initial_heading`, phase `initial_phase`), then runs the robot
    with the `initial_gait` to the first stride boundary, where the first observation is taken (its reward
    terms are 0). All of it comes from the env's own random stream: `reset(seed=s)` seeds it with `s`
    (the same stream as `BatchSim(1)` seeded `s`); a first reset without a seed seeds it from
    `env.np_random`; later resets without a seed continue it.

    ## Episode End
    ### Termination
    The episode terminates when the COM falls below `fall_height` (`info["reason"]` 1), a stance leg
    becomes impossible (hip at or below the foot, or shorter than `plant.min_leg_fraction` of its rest
    length: 2), the state diverges (3) or the core caught an internal error (6). Stepping an ended episode
    repeats its last result until reset.
    ### Truncation
    Through `gymnasium.make`, after `max_episode_steps` strides (default 200), by Gymnasium's TimeLimit
    (which `gymnasium.make` always adds, with its own `max_episode_steps`): the env gives the core a
    stride limit of 10^9, so it never cuts an episode first, and `info["reason"]` stays 0. The vector
    envs' core truncates by the same rule (`task.max_strides`), so they report a time limit exactly as
    this env does. The core also truncates a stride with more than `plant.max_events_per_stride`
    contact events (4, event_storm), and one that takes the error-controlled stepper more than
    `plant.max_steps_per_stride` steps (7, step_budget: a plant too stiff for an explicit stepper).

    ## Arguments
    ```python
    import gymnasium as gym
    import rhex_gym  # registers RHexSLIP-v0
    env = gym.make("RHexSLIP-v0", target_speed=(0.5, 1.2), perturbation_probability=0.2)
    ```

    | Parameter                  | Type              | Default         | Description                               |
    |----------------------------|-------------------|-----------------|-------------------------------------------|
    | `config`                   | str, dict, None   | `None`          | Plant config: TOML path or dict (a)       |
    | `target_speed`             | float, (lo, hi)   | `0.55`          | Target speed, m/s, drawn per episode      |
    | `speed_weight`             | float             | `1.0`           | Weight of `reward_speed`                  |
    | `stability_weight`         | float             | `0.5`           | Weight of `reward_stability`              |
    | `energy_weight`            | float             | `0.05`          | Weight of `reward_energy`                 |
    | `survive_bonus`            | float             | `1.0`           | `reward_survive` per stride survived      |
    | `fall_height`              | float             | `0.05`          | A COM below this height (m) is a fall     |
    | `perturbation_probability` | float             | `0.0`           | Chance of a touchdown perturbation        |
    | `perturbation_speed`       | float, (lo, hi)   | `(-0.4, 0.4)`   | Speed change, m/s (m means (-m, m))       |
    | `perturbation_heading`     | float, (lo, hi)   | `(-0.4, 0.4)`   | Heading change, rad (likewise)            |
    | `perturbation_phase`       | float, (lo, hi)   | `(-0.04, 0.04)` | Clock shift, s (likewise)                 |
    | `c`                        | None, float, pair | `None`          | Leg damping, N s/m (b)                    |
    | `k`                        | None, float, pair | `None`          | Leg stiffness, N/m (b)                    |
    | `mass`                     | None, float, pair | `None`          | Body mass, kg (b)                         |
    | `supply_voltage`           | None, float, pair | `None`          | Motor supply voltage, V (b)               |
    | `lo_rule`                  | None, str, dict   | `None`          | Liftoff rule or a weight mix by name (c)  |
    | `clock_jitter`             | None, float, pair | `None`          | Relative std of a t_c jitter (b)          |
    | `initial_gait`             | str               | `"jogging"`     | Preset gait of the warm-up after reset    |
    | `initial_speed`            | float, (lo, hi)   | `(0.6, 1.0)`    | Speed at the starting touchdown, m/s      |
    | `initial_heading`          | float, (lo, hi)   | `(-0.3, 0.0)`   | Starting heading, rad                     |
    | `initial_phase`            | float, (lo, hi)   | `(-0.01, 0.01)` | Starting touchdown phase, s               |
    | `terrain`                  | dict, None        | `None`          | Ground of every episode (f)               |
    | `terrain_height_std`       | None, float, pair | `None`          | Rough ground: tread height std, m (f)     |
    | `terrain_patch_length`     | None, float, pair | `None`          | Rough ground: mean tread length, m (f)    |
    | `terrain_sensor`           | bool              | `False`         | `ground_ahead` in the observation (e)     |
    | `inertia`                  | None, float, pair | `None`          | Pitch inertia, kg m^2 (b, h)              |
    | `hip_spacing`              | None, float, pair | `None`          | Hip spacing d, m (b, h)                   |
    | `action_bounds`            | dict, None        | `None`          | Range per action field, over the defaults |
    | `render_mode`              | str, None         | `None`          | A render mode of `metadata` (d)           |
    | `width`, `height`          | int               | `480`, `320`    | Frame size, px                            |
    | `numerics`                 | str, None         | `None`          | `"env"` or `"analysis"` tier (g)          |

    (a) `robot`, `motor`, `plant`, `gait`, `initial`; None: the paper's values. (b) None keeps the
    config's value; a number fixes it; `(lo, hi)` draws it uniformly per episode (`clock_jitter`:
    the standard deviation of t_c's relative jitter per stride, at most 0.2). (c) `vertical_force`,
    `leg_force`, `literal_eq14`, `rest_length`, e.g. `{"vertical_force": 0.7, "leg_force": 0.3}`.
    (d) `"rgb_array"` draws the robot now (body, both tripods' legs, ground, COM trail), one frame per
    step, so `metadata["render_fps"]` is then the strides per second of `initial_gait` (1 / t_c):
    `gymnasium.wrappers.RecordVideo` plays at real time while the strides last that long.
    `"rgb_array_list"` gives the last stride's frames at `metadata["render_fps"]` (50) on the episode's
    clock, so an episode's lists concatenated are real time whatever each stride's length:
    `rhex_gym.envs.RecordVideo` records all of them. `"human"` shows each stride at real time in a
    pygame window (`pip install "rhex-gym[render]"`).
    (f) `terrain` is a `[terrain]` table of the plant config (`kind` = `flat`, `step`, `stairs`,
    `random_steps`; docs/TERRAIN.md), None: the config's. Either rough-ground kwarg makes every episode
    `random_steps` ground, seeded from the env's stream, with the height std and the mean tread length
    (treads uniform in [0.5, 1.5] of it) drawn per episode like (b).
    (g) The accuracy of the stride (`[plant] numerics`, docs/MODEL.md): None keeps the config's, and an env
    whose config names none steps in the `"env"` tier (stride-map error <= 1e-8 relative to the analysis
    tier, below the float32 observation's resolution); `"analysis"` is the tier of the analyses (<= 1e-10).
    (h) Only under the pitching body (`[plant] body = "pitching"`, docs/PITCHING.md): the point body
    refuses them by name.

    A number is any real number (NumPy scalars too, not a bool or a string); a range a number or a
    `(lo, hi)` list, tuple or array. A kwarg, seed or reset option of the wrong type or value raises
    `rhex_gym.ConfigError` naming it, its value and what is allowed.

    `reset(options=...)` overrides, for that episode only, any of `c`, `k`, `mass`, `supply_voltage`,
    `lo_rule` (a name), `clock_jitter` and `target_speed` (the other domain parameters keep the previous
    episode's values). `set_domain(**params)` fixes domain parameters for all following episodes
    (`set_domain()` restores the randomisation), `get_domain()` returns those in force, and
    `set_task(**kwargs)` changes any task kwarg above (`target_speed` to `initial_phase`) from the next
    reset on.

    `info` holds the four reward terms and the core's diagnostics, as floats: `x_position`, `x_velocity`
    (the stride's mean speed), the stride (`stride_duration`, `touchdowns`, `events`, `rhs_evals`,
    `electrical_energy`, `cost_of_transport`, `liftoff_below_ground`, `stretched_steps`, `strides`,
    `time`), the touchdown
    (`td_speed`, `td_heading`, `td_phase`, `td_height`), the ground (`td_ground`, `next_ground`,
    `terrain_height_std`, `terrain_patch_length`), the perturbation applied (`perturbed`,
    `perturb_speed`, `perturb_heading`, `perturb_phase`), the domain in force (`c`, `k`, `mass`,
    `supply_voltage`, `lo_rule` as an index into the rule names of (c), `clock_jitter`) and `reason`.

    The env pickles (and deep-copies) with its full state, the core's included, so a copy continues
    exactly as the original.

    ## Version History
    * v0: Initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array", "rgb_array_list"], "render_fps": 50}

    def __init__(
        self,
        config: str | Mapping[str, Any] | None = None,
        target_speed: float | Sequence[float] = 0.55,
        speed_weight: float = 1.0,
        stability_weight: float = 0.5,
        energy_weight: float = 0.05,
        survive_bonus: float = 1.0,
        fall_height: float = 0.05,
        perturbation_probability: float = 0.0,
        perturbation_speed: float | Sequence[float] = (-0.4, 0.4),
        perturbation_heading: float | Sequence[float] = (-0.4, 0.4),
        perturbation_phase: float | Sequence[float] = (-0.04, 0.04),
        c: float | Sequence[float] | None = None,
        k: float | Sequence[float] | None = None,
        mass: float | Sequence[float] | None = None,
        supply_voltage: float | Sequence[float] | None = None,
        lo_rule: str | Mapping[str, float] | None = None,
        clock_jitter: float | Sequence[float] | None = None,
        initial_gait: str = "jogging",
        initial_speed: float | Sequence[float] = (0.6, 1.0),
        initial_heading: float | Sequence[float] = (-0.3, 0.0),
        initial_phase: float | Sequence[float] = (-0.01, 0.01),
        terrain: Mapping[str, Any] | None = None,
        terrain_height_std: float | Sequence[float] | None = None,
        terrain_patch_length: float | Sequence[float] | None = None,
        terrain_sensor: bool = False,
        inertia: float | Sequence[float] | None = None,
        hip_spacing: float | Sequence[float] | None = None,
        action_bounds: Mapping[str, Sequence[float]] | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 320,
        numerics: str | None = None,
    ):
        settings = {k_: v for k_, v in locals().items() if k_ not in ("self", "__class__")}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode = {render_mode!r}; allowed: {self.metadata['render_modes']}")
        render_size(width, height)  # checked without a render mode too, so that a bad value shows at once
        self._settings = settings
        self.render_mode = render_mode
        self._low, self._high = rspaces.action_bounds(action_bounds)
        self._low_list, self._high_list = self._low.tolist(), self._high.tolist()
        self._sim = build_sim(settings, 1, 1, self._max_strides())
        self._leg_length = leg_length(self._sim)
        self.action_space = rspaces.action_space()
        check_render_body(self.render_mode, self._sim)
        obs_space = rspaces.observation_space(self._low, self._high, self._leg_length, self._sim)
        self._obs_low, self._obs_high = obs_space.low, obs_space.high
        self.observation_space = obs_space
        self.obs_names: tuple[str, ...] = tuple(self._sim.observation_names)
        self._core_seeded = False
        self._pending_task: dict[str, Any] | None = None
        self._domain_override: dict[str, Any] | None = None
        self._gait = np.zeros(6)  # gait in force (from the last observation), for drawing flight legs
        self._frames: Frames | None = None
        self._window: Window | None = None
        if render_mode is not None:
            self._frames = Frames(RobotRenderer(width, height, self._leg_length), self.metadata["render_fps"])
        if render_mode == "human":
            self._window = Window(*render_size(width, height), self.metadata["render_fps"])
        self._set_render_fps()

    def _set_render_fps(self) -> None:
        """One frame per step (``rgb_array``) plays at real time at the initial gait's stride rate."""
        if self.render_mode == "rgb_array":
            self.metadata = {**type(self).metadata, "render_fps": stride_rate(self._settings["initial_gait"])}

    # -- Gymnasium API ---------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        seed = inputs.seed("seed", seed)  # NumPy's ints too (Gymnasium takes only Python's)
        core_options = inputs.reset_options(options)
        super().reset(seed=seed)
        if self._pending_task is not None:
            self._apply_task()
            self._core_seeded = False
        if seed is not None:
            core_seed: int | None = seed % 2**64
        elif not self._core_seeded:
            # The core's stream then follows from np_random's seed, as Gymnasium's seeding requires.
            core_seed = int(self.np_random.integers(2**63))
        else:
            core_seed = None  # continue the core's own stream
        self._core_seeded = True
        obs, info = self._sim.reset(seed=core_seed, options=core_options)
        np.clip(obs, self._obs_low, self._obs_high, out=obs)
        self._gait = obs[0, rspaces.GAIT_IN_OBS].astype(np.float64)
        if self._frames is not None:
            self._sim.capture([0])  # a reset starts a new simulation, which records nothing yet
            state = self._sim.get_state()
            y = float(state["y"][0])
            pose = pose_from_state(state, 0, self._gait, self._leg_length)
            self._frames.start(pose, self._sim.ground(0, y - 2, y + 98))
            self._set_render_fps()  # set_task may have changed the initial gait
            if self._window is not None:
                self._window.show([self._frames.frame()])
        return obs[0], {k_: float(v[0]) for k_, v in info.items()}

    def step(self, action):
        a = rspaces.float_actions(action)
        if a.shape != (6,):
            raise ActionError(f"action must have shape (6,); got shape {a.shape}")
        gait = rspaces.single_action_to_physical(a.tolist(), self._low_list, self._high_list)
        # The info as one table (a view per key would cost more than this env's step; issue 12).
        obs, reward, terminated, truncated, table = self._sim.step_table(np.array([gait]))
        np.minimum(np.maximum(obs, self._obs_low, out=obs), self._obs_high, out=obs)  # np.clip, cheaper
        if self._frames is not None:
            self._gait = obs[0, rspaces.GAIT_IN_OBS].astype(np.float64)
            self._frames.add_stride(self._sim.trajectory(0))
            if self._window is not None:
                self._window.show(self._frames.stride_frames())
        return (
            obs[0],
            float(reward[0]),
            bool(terminated[0]),
            bool(truncated[0]),
            dict(zip(_INFO_ROWS, table[:, 0].tolist())),
        )

    def render(self):
        if self.render_mode is None:
            self._warn_no_render_mode("gym.make")
            return None
        assert self._frames is not None
        if self.render_mode == "rgb_array_list":
            return self._frames.stride_frames()
        if self.render_mode == "human":
            assert self._window is not None
            self._window.show([self._frames.frame()])
            return None
        return self._frames.frame()

    def close(self):
        if self._window is not None:
            self._window.close()
        super().close()

    def __getstate__(self):
        state = self.__dict__.copy()
        if state.get("_window") is not None:  # a window does not pickle: a copy opens its own
            state["_window"] = (state["_window"].size, state["_window"].fps)
        return state

    def __setstate__(self, state):
        window = state.get("_window")
        self.__dict__.update(state)
        if window is not None:
            self._window = Window(*window[0], window[1])

    # -- Domain ----------------------------------------------------------------------------------------

    def _max_strides(self) -> int:
        return CORE_MAX_STRIDES  # TimeLimit truncates this env (see Truncation)

    def get_domain(self) -> dict[str, Any]:
        """The domain parameters in force this episode: ``c``, ``k``, ``mass``, ``supply_voltage``,
        ``lo_rule`` (name), ``clock_jitter``."""
        return dict(self._sim.get_domain(0))

    def set_domain(self, **params: Any) -> None:
        """Fixes domain parameters for the following episodes: those given to their values, the others to
        the values of the current episode. ``set_domain()`` restores the per-episode randomisation."""
        if not params:
            self._domain_override = None
            self._sim.set_domain(0, None)
            return
        full = domain_override(self._domain_override or self._sim.get_domain(0), params)
        self._sim.set_domain(0, full)
        self._domain_override = full
