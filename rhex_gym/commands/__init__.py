"""One module per ``rhex-gym`` subcommand; each has ``add_parser(sub)`` and ``main(args)``."""
