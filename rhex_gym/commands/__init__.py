"""The ``rhex-gym`` subcommands, one module each with ``add_parser(sub)`` and ``main(args)``: they parse
arguments and print; the work lives in library modules (``rhex_gym.analysis``, ``rhex_gym.rl``)."""

from rhex_gym._rhex import limits

#: The liftoff rules by name, the core's list (``LiftoffRule::NAMES``).
LO_RULES = ", ".join(limits()["lo_rules"])


def add_plant_options(p, lo_rule_default: str = "the config's") -> None:
    """``--config`` and ``--lo-rule``, shared by the analysis commands. Left unset, neither overrides
    the config (docs/CLI.md)."""
    p.add_argument("--config", help="plant config TOML (robot, motor, plant, gait, initial; e.g. configs/slip.toml)")
    p.add_argument("--lo-rule", help=f"liftoff rule: {LO_RULES} (default: {lo_rule_default})")
