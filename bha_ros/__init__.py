"""bha_ros: simulator, pressure gateway, controller and bag tools for the Festo BHA trunk."""

__version__ = "0.1.0"
