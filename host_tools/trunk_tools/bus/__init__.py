"""The python-can scripts on a live bus: monitor, command, log; the host's HOST_CMD frames."""
