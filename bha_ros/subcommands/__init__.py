"""The offline `bha` subcommands: argparse and output over the pure packages (model, bag,
can, sensors, identify), which hold no command-line code. bha_ros.cli imports each module
only when its command is given; nothing here is imported by a library module."""
