"""The `bha` commands of the pure packages (model, bag and analysis, can, sensors, identify):
argparse, handlers and output, so that those packages hold no command-line code.
bha_ros.cli imports each module only when its command is given; no library module or node
imports them (test/test_layering.py)."""
