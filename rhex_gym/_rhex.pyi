"""Type stub of the compiled core ``rhex_gym._rhex`` (kept honest by ``mypy.stubtest`` in CI)."""

from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from typing_extensions import final

__all__ = [
    "BatchSim",
    "presets",
    "load_config",
    "config_json",
    "task_defaults_json",
    "schema_json",
    "limits",
    "observation_bounds",
    "gait_table_json",
    "analyze_json",
    "pitching_trace_json",
    "pitching_cost_json",
    "pitching_claims_json",
    "pitching_attractor_json",
    "pitching_run_trace_json",
    "attractor_json",
    "atlas_json",
    "pitching_atlas_json",
    "pitching_gait_table_json",
    "pitching_body_json",
    "section_trajectory",
    "slow_sweep",
    "terrain_json",
    "gait_library_json",
    "linear_design_json",
    "control_constants",
    "stride_feedback",
    "pitching_control_json",
    "pitching_library_json",
    "pitching_terrain_json",
    "RhexError",
    "ConfigError",
    "ActionError",
    "IntegrationError",
    "__version__",
]

__version__: str

class RhexError(Exception):
    """Root of every error raised by rhex-gym's core."""

class ConfigError(RhexError):
    """A configuration value is unknown, of the wrong type or out of range."""

class ActionError(RhexError):
    """An action is malformed or outside its allowed range."""

class IntegrationError(RhexError):
    """The simulation could not continue."""

_Seed = int | list[int | None] | None
_StepOut = tuple[
    npt.NDArray[np.float32],
    npt.NDArray[np.float64],
    npt.NDArray[np.bool_],
    npt.NDArray[np.bool_],
    dict[str, npt.NDArray[np.float64]],
]

@final
class BatchSim:
    """N independent RHex-SLIP robots in Rust; one ``step`` is one stride of every robot.

    ``config``: plant config (TOML path, dict, or object with ``to_dict()``; None: the paper's
    values). ``task``: task dict (target speed, reward weights, perturbations, domain
    randomisation, starting states). ``seed``: int (env i gets seed + i) or a per-env list.
    ``num_threads``: worker threads (default: the CPUs this process may use, capped by
    ``OMP_NUM_THREADS``, which Ray sets to a worker's allotment). Results are bit-identical whatever the
    batch size and thread count.

    One object may be shared by several Python threads: their calls are serialised (each call runs
    whole, the others wait with the GIL released). A pickled state is untrusted input: unpickling
    checks it as construction checks its arguments and raises ``ConfigError`` naming the field.
    """

    obs_names: ClassVar[list[str]]
    info_names: ClassVar[list[str]]
    reward_names: ClassVar[list[str]]
    info_rows: ClassVar[list[str]]
    def __new__(
        cls,
        num_envs: int,
        config: Any = None,
        seed: _Seed = None,
        num_threads: int | None = None,
        task: Any = None,
    ) -> BatchSim: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def num_threads(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def observation_names(self) -> list[str]:
        """This batch's observation entries: ``obs_names``, then ``pitch``, ``pitch_rate`` under the
        pitching body."""
    @property
    def extra_obs_bounds(self) -> dict[str, tuple[float, float]]:
        """Bounds of the entries appended to ``obs_names`` (empty under the point body)."""
    @property
    def body(self) -> str:
        """``"point"`` or ``"pitching"`` (``[plant] body``)."""
    @property
    def config_toml(self) -> str:
        """The plant config shared by the envs, as TOML."""
    @property
    def config_json(self) -> str:
        """The plant config shared by the envs, as JSON."""
    @property
    def leg_length(self) -> float:
        """``robot.leg_length`` of the plant config, m."""
    @property
    def task_json(self) -> str:
        """The task spec, as JSON."""
    def reset(
        self, seed: _Seed = None, mask: list[bool] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, npt.NDArray[np.float64]]]:
        """Resets the envs where ``mask`` is True (all when None); ``options`` are one-shot overrides
        (c, k, mass, supply_voltage, lo_rule, clock_jitter, target_speed). Returns ``(obs, info)``."""
    def step(self, actions: npt.NDArray[np.floating[Any]], mask: list[bool] | None = None) -> _StepOut:
        """One stride of every env where ``mask`` is True (all when None) with ``actions`` of shape
        (N, 6): physical (t_c, duty, phi_s, phi_o, K_p, K_d). Masked-out envs neither move nor draw
        from their RNG. Returns ``(obs, reward, terminated, truncated, info)``."""
    def step_table(
        self, actions: npt.NDArray[np.floating[Any]], mask: list[bool] | None = None
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        npt.NDArray[np.float64],
    ]:
        """As ``step``, with the info as one ``(len(info_rows), N)`` array: row k is ``info_rows[k]``."""
    def step_autoreset(
        self,
        actions: npt.NDArray[np.floating[Any]],
        autoreset: Literal["next_step", "same_step"],
        reset_mask: list[bool] | None = None,
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
    ]:
        """One step with Gymnasium's autoreset inside it, one call however many envs end: ``"next_step"``
        resets the envs of ``reset_mask`` instead of stepping them (reset observation and info, reward 0,
        flags False); ``"same_step"`` resets an env that ends within the step (the step's reward and flags,
        the reset's observation and info). Returns ``(obs, reward, terminated, truncated, table,
        final_mask, final_obs, final_table)``: ``table`` as :meth:`step_table`'s, and where ``final_mask``
        is True the ended step's own observation and info (zeros elsewhere)."""
    def advance(self, ticks: int) -> None:
        """Advances every env by ``ticks`` control ticks with its current gait."""
    def get_state(self) -> dict[str, npt.NDArray[np.float64]]:
        """``t``, ``y``, ``z``, ``vy``, ``vz`` (N,); ``stance``, ``foot``, ``foot_z``, ``phi``, ``zeta`` (N, 2)."""
    def ground(self, index: int, y0: float, y1: float) -> npt.NDArray[np.float64]:
        """The treads of env ``index``'s ground over ``[y0, y1]`` as rows ``(start, end, height)``, m."""
    def set_state(self, index: int, state: dict[str, float]) -> None:
        """Sets ``y``, ``z``, ``vy``, ``vz`` of env ``index``."""
    def get_domain(self, index: int) -> dict[str, Any]:
        """The domain parameters in force in env ``index``."""
    def set_domain(self, index: int, params: dict[str, Any] | None = None) -> None:
        """Fixes domain parameters of env ``index`` for its next episodes, field by field (a value of
        None clears that field's override); ``params=None`` clears all."""
    def check_task(self, task: dict[str, Any]) -> None:
        """Checks a task spec against this batch's config, as construction does, without applying it."""
    def set_task(self, task: dict[str, Any]) -> None:
        """Gives every env this task spec, at once (the envs' next reset draws from it)."""
    def get_params(self, index: int) -> dict[str, Any]:
        """The first name of :meth:`get_domain`."""
    def set_params(self, index: int, params: dict[str, Any] | None = None) -> None:
        """The first name of :meth:`set_domain`."""
    def capture(self, indices: list[int], enabled: bool = True) -> None:
        """Starts or stops control-rate trajectory capture for ``indices``."""
    def trajectory(self, index: int, clear: bool = True) -> dict[str, npt.NDArray[np.float64]]:
        """The captured samples of env ``index``."""
    def __getstate__(self) -> bytes: ...
    def __setstate__(self, state: bytes) -> None: ...
    def __getnewargs__(self) -> tuple[int]: ...
    def __len__(self) -> int: ...

def presets() -> list[dict[str, Any]]:
    """The preset gaits of Table 3 (plus ``jogging_table3``, t_c as printed)."""

def limits() -> dict[str, Any]:
    """The core's limits: ``gait``, ``domain``, ``task`` ({name: (lo, hi)}), ``domain_keys`` (the domain
    parameters), ``lo_rules`` (the liftoff rules by name; ``info["lo_rule"]`` is an index into it),
    ``max_stride_periods`` and ``clock_jitter_clamp``."""

def observation_bounds(low: Any, high: Any, leg_length: float) -> dict[str, tuple[float, float]]:
    """``{name: (lo, hi)}`` of every observation entry, in observation order, for physical action bounds
    ``low``, ``high`` (six values each) and rest leg length ``leg_length`` (m)."""

def load_config(config: Any = None) -> str:
    """Validates a config and returns it as TOML with every default filled in."""

def config_json(config: Any = None) -> str:
    """Validates a config and returns it as JSON with every default filled in."""

def task_defaults_json() -> str:
    """The task spec's defaults (``BatchSim(task=...)``) as JSON."""

def schema_json() -> str:
    """The core's schema as JSON (``rhex_gym.schema``): task, domain, action, lo_rules, observation,
    rewards, diagnostics; each entry's name, default, range or choices, unit and doc."""

def gait_table_json(config: Any = None, strides: int = 100, lo_rule: str | None = None) -> str:
    """Every preset gait simulated for ``strides`` strides, as JSON rows."""

def analyze_json(config: Any = None, gait: str | None = None, lo_rule: str | None = None) -> str:
    """Periodic gait, eigenvalues and recovery, as JSON."""

def pitching_trace_json(config: Any = None, gait: str | None = None, dt: float = 0.002) -> str:
    """One stride of the pitching body beside the point model's, as JSON."""

def pitching_cost_json(config: Any = None, gait: str | None = None, strides: int = 200, rounds: int = 3) -> str:
    """The cost of a stride of each body at a gait's periodic gait, as JSON."""

def pitching_claims_json(config: Any = None, gait: str | None = None, lo_rule: str | None = None) -> str:
    """A gait under the pitching body for the claims: analyze's record and its perturbation recovery, as JSON."""

def pitching_attractor_json(
    config: Any = None, gait: str | None = None, lo_rule: str | None = None, strides: int = 6000
) -> str:
    """Sec. 3.2's long run under the pitching body, classified, as JSON."""

def pitching_run_trace_json(
    config: Any = None, gait: str | None = None, settle: int = 6, strides: int = 8, dt: float = 0.04
) -> str:
    """Strides of the pitching body sampled every dt s (COM, pitch, hips, feet), as JSON."""

def attractor_json(
    config: Any = None, gait: str | None = None, lo_rule: str | None = None, strides: int = 6000
) -> str:
    """A long run, classified, as JSON."""

def atlas_json(
    points: list[tuple[float, float]],
    x_name: str,
    y_name: str,
    config: Any = None,
    gait: str | None = None,
    lo_rule: str | None = None,
    num_threads: int | None = None,
) -> str:
    """Atlas cells at ``points``, as JSON."""

def pitching_atlas_json(
    points: list[tuple[float, float]],
    x_name: str,
    y_name: str,
    config: Any = None,
    gait: str | None = None,
    lo_rule: str | None = None,
    num_threads: int | None = None,
) -> str:
    """Atlas cells at ``points`` under the pitching body (``plant.body = "pitching"``), as JSON."""

def pitching_gait_table_json(config: Any = None, strides: int = 100, lo_rule: str | None = None) -> str:
    """Every preset gait under the pitching body for ``strides`` strides, as JSON rows."""

def pitching_body_json(config: Any = None) -> str:
    """The config's pitching body (``[body]`` with every default), as JSON."""

def section_trajectory(
    x: list[float], strides: int, config: Any = None, gait: str | None = None, lo_rule: str | None = None
) -> dict[str, npt.NDArray[np.float64]]:
    """Control-rate samples of ``strides`` strides from the section state ``x``."""

def slow_sweep(config: Any = None, gait: str | None = None) -> tuple[float, float]:
    """The clock's slow sweep (start, end), rad, as the config's ``[plant]`` reads ``phi_o``."""

def terrain_json(
    gaits: list[str],
    config: Any = None,
    lo_rule: str | None = None,
    tolerance: float = 1e-4,
    recovery_step: float = ...,  # -0.03 (pyo3 does not print a negative default)
    num_threads: int | None = None,
) -> str:
    """Per gait dP/dh, the largest survivable step down and up and the recovery after a step, as JSON
    (schema ``rhex-gym.terrain/1``)."""

def gait_library_json(
    speeds: list[float], seeds: list[str], t_lo: float = 0.25, t_hi: float = 1.0, config: Any = None
) -> str:
    """Period-1 gait branches over t_c from each seed preset and the library entry at each speed, as JSON."""

def linear_design_json(
    x: list[float], gait: list[float], q: list[float], r: list[float], config: Any = None, basin: bool = True
) -> str:
    """A, B_prev2, B_prev, B, controllability, the LQR gain, the predicted closed loop and (``basin``) the
    basin scans along the paper's kick at a gait, as JSON."""

def pitching_control_json(
    gaits: list[str],
    config: Any = None,
    q: list[float] | None = None,
    r: list[float] | None = None,
    kicks: bool = True,
) -> str:
    """The linear design at each preset's period-1 gait under the config's pitching body (schema
    ``rhex-gym.library.pitching/1``), as JSON."""

def pitching_terrain_json(
    gaits: list[str],
    config: Any = None,
    lo_rule: str | None = None,
    tolerance: float = 1e-4,
    num_threads: int | None = None,
) -> str:
    """Per gait the largest single step down and up survived under the pitching body, beside the point
    model's, as JSON (schema ``rhex-gym.terrain.pitching/1``)."""

def pitching_library_json(
    speeds: list[float],
    seeds: list[str],
    t_lo: float = 0.25,
    t_hi: float = 1.0,
    config: Any = None,
    design: bool = True,
) -> str:
    """Branches of period-1 pitching gaits continued in t_c from each seed and the entry (with ``design``, the
    linear design) at each target speed under the config's pitching body (schema
    ``rhex-gym.library.pitching.speeds/1``), as JSON."""

def control_constants() -> dict[str, Any]:
    """The stride controller's ``state_scale``, ``gait_scale`` and ``z_limit``, and ``paper_kick`` (Sec. 3.3's
    combined kick: m/s, rad, s)."""

def stride_feedback(u_star: Any, k: Any, z: Any) -> list[float]:
    """The stride controller's law: the gait ``u* - K sat(z)`` (``z``: 9, 10, 15 or 16 entries, ``K``: 6 rows of
    ``len(z)``), each entry of ``z`` saturated at ``z_limit`` of its scale, clipped to the gait bounds."""
