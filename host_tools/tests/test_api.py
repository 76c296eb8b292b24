"""The Python API (`import trunk_tools`): the command line's names and messages, results equal to the CLI's
bit for bit, the trace as numpy arrays, rows from sweeps, figures as Figure objects, and the example
script."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import trunk_tools
from trunk_tools.build_tree import HOST_TOOLS_DIR, child_env

SHORT = dict(hold=0.3, settle=0.3)


@pytest.fixture(scope="module")
def run_a(build_dir):
    return trunk_tools.run(model="A", kp=200, ts=0.15, build=build_dir, **SHORT)


@pytest.fixture(scope="module")
def fell_backward(build_dir):
    # the rigid trunk at Ts 0.3 swings past upright and falls backward, head first
    r = trunk_tools.run(model="rigid", ts=0.3, build=build_dir)
    assert r.outcome == "fell_backward", r
    return r


def cli_json(trunk_sim, *args):
    p = subprocess.run([str(trunk_sim), "run", *args, "--json"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_import_loads_no_numerics():
    code = "import sys, trunk_tools; print('numpy' in sys.modules, 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=child_env(), check=True)
    assert out.stdout.split() == ["False", "False"]
    assert set(trunk_tools.__all__) <= set(dir(trunk_tools))


def test_run_equals_the_cli_bit_for_bit(trunk_sim, run_a):
    cli = cli_json(trunk_sim, "--model", "A", "--kp", "200", "--ts", "0.15", "--hold", "0.3", "--settle", "0.3")
    assert run_a.trajectory_sha256 == cli["trajectory_sha256"]
    for key in cli:  # every key of the JSON is an attribute
        if key != "wall_s":
            assert getattr(run_a, key) == cli[key], key
    assert run_a.params["k_low"] == 200.0 and run_a.params["control_period_us"] == 1000
    with pytest.raises(AttributeError, match="no attribute 'peak_torque'"):
        run_a.peak_torque  # noqa: B018


def test_trace_is_numpy_one_row_per_control_cycle(run_a):
    tr = run_a.trace
    assert isinstance(tr.t, np.ndarray) and isinstance(tr.hip_torque_Nm, np.ndarray)
    assert np.allclose(np.diff(tr.t), 0.001)  # 1 kHz control cycle
    assert len(tr) == run_a.cycles
    assert tr.t[0] == pytest.approx(-0.3, abs=1.5e-3) and tr.t[-1] == pytest.approx(run_a.t_end_s, abs=1.5e-3)
    # the peak |hip torque| after t = 0 in the trace is the JSON's (the trace holds the applied command)
    after = tr.t >= 0
    assert np.max(np.abs(tr.hip_torque_Nm[after])) == pytest.approx(run_a.peak_hip_torque_Nm, rel=1e-6)
    assert tr.trunk_length_m() == pytest.approx(1.0, abs=1e-6)  # model A: 4 x 0.25 m


def test_trace_as_a_dataframe_is_the_numpy_trace_and_shows_the_phases(run_a):
    import pandas as pd  # pinned in requirements.txt; the API itself imports it only here

    tr = run_a.trace
    df = tr.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == len(tr) == run_a.cycles
    assert list(df.columns) == ["t_s", "phase", *[c for c in tr.columns if c != "t_s"]]
    for name, col in tr.columns.items():  # every column bit for bit the numpy array's (NaN where it is NaN)
        assert df[name].dtype == col.dtype and np.array_equal(df[name].to_numpy(), col, equal_nan=True), name
    assert df["phase"].tolist() == tr.phase
    # The firmware's phases, from the frame as a script reads it: Idle before t = 0, Running for 8·Ts, then Hold.
    span = df.groupby("phase", sort=False)["t_s"].agg(["min", "max", "count"])
    assert list(span.index) == ["Idle", "Running", "Hold"]
    assert span.loc["Running", "count"] == round(8 * 0.15 / 0.001)
    assert span.loc["Running", "min"] == pytest.approx(0.0, abs=1.5e-3)
    assert span.loc["Hold", "min"] == pytest.approx(8 * 0.15, abs=1.5e-3)
    after = df[df["t_s"] >= 0]
    assert after["hip_torque_Nm"].abs().max() == pytest.approx(run_a.peak_hip_torque_Nm, rel=1e-6)


def test_trace_dataframe_needs_pandas_only_when_asked(run_a, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # as on a machine without pandas
    with pytest.raises(ImportError, match="needs pandas"):
        run_a.trace.to_dataframe()
    assert len(run_a.trace.hip_torque_Nm) == run_a.cycles  # the numpy trace does not need it


@pytest.mark.parametrize("kwargs", [
    dict(model="A", kp=200, ts=0.1505),
    dict(model="A", ts=0.15),
    dict(model="A", kp=20, ts=0.15),
    dict(model="Z", kp=200, ts=0.15),
    dict(model="A", kp=200, ts=float("nan")),
    dict(model="A", kp=200, ts=0.15, control_hz=3000),
])
def test_bad_parameters_raise_value_error_with_the_cli_message(trunk_sim, build_dir, kwargs):
    from trunk_tools.sim.api import cli_args
    p = subprocess.run([str(trunk_sim), "run", *cli_args(**kwargs)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    cli_message = p.stderr.strip().removeprefix("trunk-sim: error: ")
    with pytest.raises(ValueError) as e:
        trunk_tools.run(**kwargs, build=build_dir)
    assert str(e.value) == cli_message


def test_sweep_rows_use_the_cli_names_and_equal_single_runs(build_dir, run_a):
    rows = trunk_tools.sweep(model=["A", "rigid"], kp="200,400", ts=[0.15], build=build_dir, **SHORT)
    assert [(r["model"], r["kp"]) for r in rows] == [("A", 200.0), ("A", 400.0), ("rigid", None)]
    a = rows[0]
    assert a["trajectory_sha256"] == run_a.trajectory_sha256
    assert a["control_hz"] == 1000.0 and "k_low" not in a and "control_period_us" not in a
    assert a["outcome"] == run_a.outcome and a["peak_hip_torque_Nm"] == run_a.peak_hip_torque_Nm


def test_sweep_refuses_a_bad_point_before_running(build_dir):
    with pytest.raises(ValueError, match="Ts 0.1505: .*0.001"):
        trunk_tools.sweep(model="A", kp=200, ts=[0.15, 0.1505], build=build_dir)
    with pytest.raises(ValueError, match="step must be > 0"):
        trunk_tools.sweep(model="A", kp="100:200:0", ts=0.15, build=build_dir)


# ----------------------------------------------------------------------------------------------------
# Figures, from the objects


def legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg else []


def all_texts(fig) -> list[str]:
    out = [fig._suptitle.get_text()] if fig._suptitle else []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title(), *legend_texts(ax)]
        out += [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels()]
    return out


def test_plot_of_a_fall_shows_when_and_which_point_touched(fell_backward):
    import matplotlib.pyplot as plt
    fig = trunk_tools.plot_run(fell_backward)
    top = legend_texts(fig.axes[0])
    assert "t = 0: START" in top
    assert "t = Ts = 0.3 s: support removed" in top
    assert "t > 2·Ts = 0.6 s" in top
    assert f"fell backward at t = {fell_backward.t_failure_s:.3f} s: the head touched the ground" in top
    # the pitch / height panel: the head's height and a cross where it touched, at the ground
    pitch_panel = [ax for ax in fig.axes if ax.get_ylabel() == "height [m]"][0]
    (cross,) = [ln for ln in pitch_panel.get_lines() if ln.get_label() == "head touches the ground"]
    assert cross.get_xdata()[0] == pytest.approx(fell_backward.t_failure_s, abs=1e-3)
    assert cross.get_ydata()[0] < 0.05  # the head is at the ground
    assert "head touches the ground" in legend_texts(fig.axes[2])
    # the fall backward: the trunk pitch passes 90° (upright) before the end
    (pitch,) = [ln for ln in fig.axes[2].get_lines() if ln.get_label() == "trunk pitch (hip → head)"]
    assert np.max(pitch.get_ydata()) > 120.0
    assert fell_backward.t_upright_s is not None
    assert f"upright (within 5°) at t = {fell_backward.t_upright_s:.3f} s" in top
    texts = all_texts(fig)
    assert "hip torque [N·m]" in texts and "t [s] (0: the host's START)" in texts
    assert not any("N.m" in t for t in texts)
    plt.close(fig)


def test_plot_of_a_jointed_run_has_kp_in_the_legend(run_a):
    import matplotlib.pyplot as plt
    fig = trunk_tools.plot_run(run_a)
    torque_panel = [ax for ax in fig.axes if ax.get_ylabel() == "trunk joint torque [N·m]"][0]
    assert "stiffness Kp(t): K_high 5000 → K_low 200 → K_high" in legend_texts(torque_panel)
    assert f"end t = {run_a.t_end_s:g} s: {run_a.outcome.replace('_', ' ')}" in legend_texts(fig.axes[0])
    assert not any("000000" in t for t in all_texts(fig))
    plt.close(fig)


def test_animation_axes_legend_forces_and_limits(fell_backward):
    import matplotlib.pyplot as plt
    anim = trunk_tools.animate_run(fell_backward)
    ax = anim.ax
    assert ax.get_xlabel().startswith("x [m]") and ax.get_ylabel().startswith("y [m]")
    assert any(t.startswith("contact force") for t in legend_texts(ax)) and "trunk (joints as dots)" in legend_texts(ax)
    tr = fell_backward.trace
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    for i in anim.frames:
        anim.draw(i)
        carrying = [p for p in anim.points if tr[f"{p}_fx_N"][i] != 0 or tr[f"{p}_fy_N"][i] != 0]
        assert anim.forced_points() == carrying  # an arrow exactly where a force acts: no dots for the rest
        for p in anim.chain:  # the robot stays in view, the fall included
            assert x0 < tr[f"{p}_x_m"][i] < x1 and y0 < tr[f"{p}_y_m"][i] < y1
    assert anim.quiver.minlength == 0
    anim.animation._draw_was_started = True  # drawn by hand above (no "deleted without rendering" warning)
    plt.close(anim.figure)


def test_cli_and_api_give_the_same_json(build_dir, run_a, tmp_path):
    png = tmp_path / "a.png"
    p = subprocess.run([sys.executable, "-m", "trunk_tools.sim", "--build", str(build_dir), "run", "--model", "A",
                        "--kp", "200", "--ts", "0.15", "--hold", "0.3", "--settle", "0.3", "--json", "--plot", str(png)],
                       capture_output=True, text=True, timeout=300, env=child_env())
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 1
    assert json.loads(lines[0])["trajectory_sha256"] == run_a.trajectory_sha256
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".a.*"))  # no temporary file left beside it


def test_example_script_runs(build_dir, tmp_path):
    png = tmp_path / "tuned.png"
    p = subprocess.run([sys.executable, str(HOST_TOOLS_DIR / "examples" / "tune_ts.py"), "--model", "A", "--kp", "200",
                        "--ts", "0.1,0.15", "--hold", "0.5", "--plot", str(png), "--phases"],
                       capture_output=True, text=True, timeout=600, env=dict(child_env(), TRUNK_BUILD_DIR=str(build_dir)))
    assert p.returncode == 0, p.stderr
    assert "quickest successful Ts" in p.stdout
    ts = float(p.stdout.split("quickest successful Ts ")[1].split()[0])
    assert 0.1 < ts <= 0.15
    # one millisecond less fails: the quickest is the quickest
    assert not trunk_tools.run(model="A", kp=200, ts=round(ts - 0.001, 3), hold=0.5, trace=False, build=build_dir).success
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # --phases: the trace per firmware phase (pandas); Running lasts 8·Ts, one row per 1 ms cycle
    table = {line.split()[0]: line.split()[1:] for line in p.stdout.splitlines()
             if line.split()[:1] in (["Idle"], ["Running"], ["Hold"])}
    assert list(table) == ["Idle", "Running", "Hold"]
    assert int(table["Running"][2]) == round(8 * ts / 0.001)
    assert float(table["Hold"][0]) == pytest.approx(8 * ts, abs=1.5e-3)
    peak = max(float(table["Running"][3]), float(table["Hold"][3]))
    r = trunk_tools.run(model="A", kp=200, ts=ts, hold=0.5, trace=False, build=build_dir)
    assert peak == pytest.approx(r.peak_hip_torque_Nm, abs=1e-3)
