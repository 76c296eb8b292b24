"""Host tools of the trunk-transition HIL stack, and their Python API:

    import trunk_tools
    r = trunk_tools.run(model="A", kp=200, ts=0.15)      # a RunResult: r.outcome, r.peak_hip_torque_Nm, r.trace
    r = trunk_tools.run(kp=200, ts=0.15, robot_file="bench.json", can_log="run.log")  # another robot, its CAN log
    doc = trunk_tools.identify_runs(["run.log"], fit=["kd"])  # the twin fitted to recorded runs
    fig = trunk_tools.plot_run(r)
    rows = trunk_tools.sweep(model="A", kp="200:1000:200", ts=[0.15, 0.2])
    answer = trunk_tools.tune(model="A", spread="kd=20%,masses=10%", min_success=0.9)  # ./trunk tune
    fig = trunk_tools.feasibility_map("out/sweeps.sqlite", "A")

(api.py says more; the names are loaded on first use, so `python -m trunk_tools.x` stays quick.) The
package has one sub-package per part of the architecture:

    protocol  frames on the wire: bit counts, bus load, decoding, candump logs (the DBC and E2E come from
              can_protocol's trunk_can_protocol, the layer below)
    bus       the python-can scripts: monitor, command, log, the host's HOST_CMD
    sim       the trunk-sim program (one wrapper) and its CSV trace
    sweep     SIL grids into SQLite: grid, database, executors, native binding, adaptive refinement
    tune      the setting for a robot that is not the model: uncertainty, Monte Carlo, Optuna study, maps
    report    maps from a sweep database, figures, the HTML page, run plots
    hil       the HIL session: CLI, processes, scenarios, sim control, LCM, the micro-VM

build_tree.py is the one module that knows where the checkout and its build keep things.
"""

__all__ = ["run", "RunResult", "sweep", "plot_run", "animate_run", "RunAnimation", "feasibility_map", "Trace",
           "read_trace", "robot_parameters", "RobotParameter", "RobotFileError", "tune", "identify_runs"]


def __getattr__(name: str):
    # the API on first use (PEP 562): importing a command's module does not load numpy and matplotlib
    if name in ("sweep", "tune"):  # the sub-packages, callable as the functions (sweep/__init__.py)
        import importlib
        return importlib.import_module(f"{__name__}.{name}")
    if name in __all__:
        from . import api
        return getattr(api, name)
    raise AttributeError(f"module 'trunk_tools' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
