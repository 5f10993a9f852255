"""One module per ``mars`` subcommand, each with ``register(subparsers)``."""
