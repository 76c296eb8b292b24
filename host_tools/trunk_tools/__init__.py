"""Host tools of the trunk-transition HIL stack, one sub-package per part of the architecture:

    protocol  frames on the wire: bit counts, bus load, decoding, candump logs (the DBC and E2E come from
              can_protocol's trunk_can_protocol, the layer below)
    bus       the python-can scripts: monitor, command, log, the host's HOST_CMD
    sim       the trunk-sim program (one wrapper) and its CSV trace
    sweep     SIL grids into SQLite: grid, database, executors, native binding, adaptive refinement
    report    maps from a sweep database, figures, the HTML page, run plots
    hil       the HIL session: CLI, processes, scenarios, sim control, LCM, the micro-VM

build_tree.py is the one module that knows where the checkout and its build keep things.
"""
