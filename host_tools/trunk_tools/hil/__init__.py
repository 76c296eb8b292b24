"""The HIL bench: the `./trunk hil` CLI, the session that runs inside the bus's network (native or the
micro-VM), its processes and scenarios, sim control and the LCM side of the twin."""
