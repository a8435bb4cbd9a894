"""Liveness that does not depend on the process it watches: the gateway's heartbeat to an
independent watchdog process (the dead man's switch), and the nodes' watch on their supervisor."""
