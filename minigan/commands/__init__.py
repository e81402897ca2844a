"""One module per `minigan` subcommand: `add_arguments(parser)` and `run(args) -> int`."""
