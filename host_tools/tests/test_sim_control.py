"""The sim-control tool without a twin: the messages it builds, the bad input it refuses before anything is
sent, and its answers read from TRUNK_HIL_STATUS (against a minimal responder on a private LCM port; the
real trunk-twin answers it in the HIL suite's sim-control scenario)."""
from __future__ import annotations

import json
import math
import threading
from pathlib import Path

import lcm
import pytest

from trunk_tools.hil import sim_control as sc

URL = "udpm://239.255.76.67:7698?ttl=0"  # a port of its own


@pytest.fixture(scope="module")
def types(build_dir):
    return sc.lcm_types(build_dir)


def test_reset_keeps_what_it_is_not_given(types):
    m = sc.make_control(types, "reset", model="B", ts_s=0.2)
    assert m.command == types.lcmt_sim_control.RESET and m.model == "B" and m.ts_s == 0.2
    assert m.support == "" and all(math.isnan(v) for v in (m.kd_Nms_rad, m.tension_tau_s, m.settle_s, m.hold_s,
                                                           m.head_mass_kg))
    back = types.lcmt_sim_control.decode(m.encode())
    assert back.model == "B" and math.isnan(back.kd_Nms_rad)
    assert sc.make_control(types, "reset", kd_Nms_rad=0.0, tension_tau_s=0.0).kd_Nms_rad == 0.0  # 0 is a value


@pytest.mark.parametrize("kwargs, words", [
    ({"model": "D"}, "unknown model"),
    ({"support": "hands"}, "unknown support"),
    ({"ts_s": 0.0}, "ts must be"),
    ({"ts_s": math.inf}, "ts must be"),
    ({"kd_Nms_rad": -1.0}, "kd must be"),
    ({"hold_s": math.nan}, "hold must be"),
])
def test_bad_reset_parameters_are_refused_before_sending(types, kwargs, words):
    with pytest.raises(sc.SimControlError, match=words):
        sc.make_control(types, "reset", **kwargs)


def test_start_and_stop_take_no_parameters(types):
    assert sc.make_control(types, "start").command == types.lcmt_sim_control.START
    with pytest.raises(sc.SimControlError, match="takes no parameters"):
        sc.make_control(types, "stop", model="A")
    with pytest.raises(sc.SimControlError, match="unknown sim-control command"):
        sc.make_control(types, "pause")


@pytest.mark.parametrize("state, message, command, verdict", [
    ("idle", "reset: model B, Ts 0.150 s, Kd 10.00", "reset", True),
    ("idle", "RESET refused: Ts must be a multiple of 0.001 s", "reset", False),
    ("running", "sim control RESET ignored during a run (STOP first)", "reset", False),
    ("idle", "waiting for sim control", "reset", None),
    ("settling", "", "start", True),
    ("running", "sim control START ignored during a run", "start", False),
    ("idle", "waiting for sim control", "start", None),
    ("stopped", "stopped before the end of the run", "stop", True),
    ("running", "", "stop", None),
    ("idle", "waiting for sim control", "stop", False),
])
def test_answers_are_read_from_the_status(state, message, command, verdict):
    assert sc.answered(command, sc.TwinStatus(state, message)) == verdict


def test_cli_refuses_bad_options_in_one_line(capsys, build_dir):
    assert sc.main(["reset", "--build", str(build_dir), "--ts", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sim-control: error: ts must be") and "\n" not in err
    with pytest.raises(SystemExit) as e:
        sc.main(["reset", "--model", "Z"])
    assert e.value.code == 2


def test_cli_without_a_twin_says_no_answer(capsys, build_dir):
    try:
        lcm.LCM(URL)
    except RuntimeError as e:
        pytest.skip(f"LCM cannot start here: {e}")
    assert sc.main(["start", "--build", str(build_dir), "--lcm-url", URL, "--timeout", "0.3"]) == 3
    assert "no status seen: is trunk-twin running?" in capsys.readouterr().err


def test_cli_reports_the_twins_answer(capsys, build_dir, types):
    """A responder that answers a RESET as the twin does (status 'idle', 'reset: ...' or 'RESET refused')."""
    try:
        lc = lcm.LCM(URL)
    except RuntimeError as e:
        pytest.skip(f"LCM cannot start here: {e}")
    done = threading.Event()

    def on_control(channel, data):
        c = types.lcmt_sim_control.decode(data)
        st = types.lcmt_hil_status()
        st.state, st.mode = "idle", "lockstep"
        st.message = f"reset: model {c.model}" if c.model != "rigid" else "RESET refused: not today"
        lc.publish(sc.STATUS_CHANNEL, st.encode())

    lc.subscribe(sc.CONTROL_CHANNEL, on_control)

    def serve():
        while not done.is_set():
            lc.handle_timeout(20)

    t = threading.Thread(target=serve)
    t.start()
    try:
        assert sc.main(["reset", "--build", str(build_dir), "--lcm-url", URL, "--model", "B"]) == 0
        assert capsys.readouterr().out.strip() == "reset: done; twin idle: reset: model B"
        assert sc.main(["reset", "--build", str(build_dir), "--lcm-url", URL, "--json", "--model", "rigid"]) == 1
        assert json.loads(capsys.readouterr().out)["accepted"] is False  # all of stdout: one JSON document
    finally:
        done.set()
        t.join()


def test_the_sessions_lcm_stays_on_the_host():
    """Issue 20: sim control answers only on the host: LCM's multicast with ttl 0 (its datagrams are not
    routed off the machine), as the README says."""
    from urllib.parse import parse_qs, urlparse
    from trunk_tools.hil.lcm_link import SESSION_URL
    url = urlparse(SESSION_URL)
    assert url.scheme == "udpm" and parse_qs(url.query)["ttl"] == ["0"]
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert "udpm://239.255.76.67:7667?ttl=0" in readme and SESSION_URL.startswith("udpm://239.255.76.67:7667?ttl=0")
