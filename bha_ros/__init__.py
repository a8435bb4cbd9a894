"""bha_ros: simulator, pressure gateway, controller and bag tools for the Festo BHA trunk."""


def __getattr__(name: str) -> str:
    # `bha_ros.__version__`: the installed package's version, which setup.py takes from
    # package.xml (the one source). Looked up on first use only: importing importlib.metadata
    # takes about 40 ms, which every node and `bha` command would pay at start.
    if name == "__version__":
        from importlib.metadata import version

        return version("bha_ros")
    raise AttributeError(f"module 'bha_ros' has no attribute {name!r}")
