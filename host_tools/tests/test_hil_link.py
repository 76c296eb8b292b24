"""The native HIL bus without a kernel bus: the interface facts read from recorded `ip -details -json link
show` outputs (data/ip_link/, recorded in the micro-VM with iproute2 6.1 on a vcan and on QEMU's emulated
SJA1000 controller, kvaser_pci, at 1 Mbit/s and 500 kbit/s; the bus-off one is the 1 Mbit/s recording with
the fields the kernel changes at bus-off: state BUS-OFF, carrier lost, no restart; the no-bit-rate one, a
freshly plugged adapter, is the 1 Mbit/s down recording without what such a controller lacks: no
"bittiming" (the kernel's can_fill_info leaves IFLA_CAN_BITTIMING out while the bit rate is 0) and
restart_ms 0, the default), the refusals, and the
plan of `./trunk hil` for every starting point (root or not, vcan0 absent / down / up, vcan module, --iface).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from trunk_can_protocol import dbc as dbc_mod
from trunk_tools.hil import cli as hil
from trunk_tools.hil import link as link_mod
from trunk_tools.hil.link import LinkError, parse_ip_link_json, refusal

DATA = Path(__file__).parent / "data" / "ip_link"
DBC_BPS = dbc_mod.bitrate_bps(dbc_mod.load_db())


def recorded(name: str):
    return parse_ip_link_json((DATA / f"{name}.json").read_text())


def test_the_dbc_bus_runs_at_1_mbit():
    assert DBC_BPS == 1_000_000  # the DBC's comment: "1 Mbit/s"; the recordings below are relative to it


def test_vcan_up_is_a_virtual_can_bus_without_bit_timing():
    v = recorded("vcan0")
    assert (v.name, v.kind, v.link_type, v.up) == ("vcan0", "vcan", "can", True)
    assert v.bitrate_bps is None and v.can_state is None and not v.is_controller
    assert refusal(v, DBC_BPS) is None


def test_vcan_down_is_refused_with_the_command_that_brings_it_up():
    v = recorded("vcan0_down")
    assert not v.up
    assert refusal(v, DBC_BPS) == "vcan0 is down: sudo ip link set vcan0 up"


def test_controller_at_the_dbc_bit_rate_is_accepted():
    c = recorded("can0_1000k")
    assert (c.kind, c.bitrate_bps, c.can_state, c.up, c.restart_ms) == ("can", 1_000_000, "ERROR-ACTIVE", True, 100)
    assert c.is_controller and refusal(c, DBC_BPS) is None
    assert link_mod.describe(c) == "can0: CAN controller (can), 1000 kbit/s, ERROR-ACTIVE, up"


def test_controller_at_another_bit_rate_is_refused_with_both_rates_and_the_fix():
    c = recorded("can0_500k")
    assert c.bitrate_bps == 500_000
    why = refusal(c, DBC_BPS)
    assert why.startswith("can0 runs at 500000 bit/s, the bus of the DBC runs at 1000000 bit/s")
    assert "ip link set can0 up type can bitrate 1000000" in why
    assert refusal(c, 500_000) is None  # the same interface is right for a 500 kbit/s DBC


def test_controller_with_no_bit_rate_is_refused_with_the_command_that_sets_it():
    c = recorded("can0_no_bitrate")  # a freshly plugged adapter: no bit timing, and it cannot come up without
    assert (c.kind, c.bitrate_bps, c.up) == ("can", None, False) and c.is_controller
    assert link_mod.describe(c) == "can0: CAN controller (can), no bit rate set, STOPPED, down"
    assert refusal(c, DBC_BPS) == ("can0 has no bit rate set, the bus of the DBC runs at 1000000 bit/s: "
                                   "sudo ip link set can0 down && sudo ip link set can0 up type can bitrate 1000000 "
                                   "restart-ms 100")


def test_bus_off_controller_is_refused_even_at_the_right_bit_rate():
    c = recorded("can0_1000k_busoff")
    assert c.can_state == "BUS-OFF" and c.bitrate_bps == DBC_BPS
    why = refusal(c, DBC_BPS)
    assert why.startswith("can0 is bus-off") and "type can restart" in why


def test_stopped_controller_is_refused_as_down():
    c = recorded("can0_1000k_down")
    assert c.can_state == "STOPPED" and not c.up
    assert refusal(c, DBC_BPS).startswith("can0 is down: sudo ip link set can0 down && sudo ip link set can0 up type")


def test_not_a_can_interface_is_refused():
    text = (DATA / "vcan0.json").read_text().replace('"link_type":"can"', '"link_type":"loopback"')
    assert refusal(parse_ip_link_json(text), DBC_BPS) == "vcan0 is not a CAN interface (link type loopback)"


@pytest.mark.parametrize("text", ["", "[]", "{}", "[1]", "not json", '[{"ifname":"a"},{"ifname":"b"}]'])
def test_unreadable_ip_output_is_one_error(text):
    with pytest.raises(LinkError):
        parse_ip_link_json(text)


# ---- the plan of ./trunk hil --------------------------------------------------------------------------------

@pytest.fixture
def machine(monkeypatch):
    """A kernel with SocketCAN whose user, vcan module, user namespaces and vcan0 the test sets."""
    state = {"root": False, "vcan_module": True, "userns": True, "vcan0": None, "links": {}}
    monkeypatch.setattr(hil, "kernel_has_can", lambda: True)
    monkeypatch.setattr(hil.os, "geteuid", lambda: 0 if state["root"] else 1000)
    monkeypatch.setattr(hil, "vcan_available", lambda: state["vcan_module"])
    monkeypatch.setattr(hil, "_userns_works", lambda: state["userns"])
    monkeypatch.setattr(hil.shutil, "which", lambda name: f"/usr/bin/{name}")

    def read(name):
        if name == "vcan0":
            return recorded(state["vcan0"]) if state["vcan0"] else None
        return recorded(state["links"][name]) if name in state["links"] else None

    monkeypatch.setattr(hil, "read_link", read)
    return state


@pytest.mark.parametrize("vcan0", [None, "vcan0", "vcan0_down"])
def test_root_gets_a_private_namespace_whatever_the_hosts_vcan0(machine, vcan0):
    machine.update(root=True, vcan0=vcan0)
    plan = hil.plan_bus("auto")
    assert (plan.transport, plan.namespace, plan.unshare, plan.iface) == ("native", "private", ("unshare", "-n"), "vcan0")
    assert plan.own_bus and plan.lcm_isolated


@pytest.mark.parametrize("vcan0", [None, "vcan0", "vcan0_down"])
def test_a_user_gets_a_private_user_namespace_where_vcan_is_loaded(machine, vcan0):
    machine.update(vcan0=vcan0)
    plan = hil.plan_bus("native")
    assert (plan.namespace, plan.unshare) == ("private", ("unshare", "-rn"))


def test_a_user_without_user_namespaces_uses_the_hosts_vcan0_as_it_is(machine):
    machine.update(userns=False, vcan0="vcan0")
    plan = hil.plan_bus("auto")
    assert (plan.namespace, plan.unshare, plan.own_bus, plan.lcm_isolated) == ("host", (), False, False)


@pytest.mark.parametrize("vcan_module, userns, vcan0, words", [
    (True, False, "vcan0_down", ["vcan0 is down", "CAP_NET_ADMIN", "sudo ip link set vcan0 up"]),
    (True, False, None, ["no vcan0", "CAP_NET_ADMIN", "sudo ip link add dev vcan0 type vcan"]),
    (False, True, None, ["no vcan0", "vcan module is not loaded", "sudo modprobe vcan"]),
    (False, True, "vcan0_down", ["vcan0 is down", "CAP_NET_ADMIN"]),
])
def test_a_user_who_cannot_have_a_bus_is_told_the_missing_permission_or_module(machine, vcan_module, userns, vcan0,
                                                                               words):
    machine.update(vcan_module=vcan_module, userns=userns, vcan0=vcan0)
    with pytest.raises(hil.NoBus) as e:
        hil.plan_bus("auto")
    assert all(w in str(e.value) for w in words), str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("root", [False, True])
def test_iface_uses_the_existing_interface_as_it_is_without_a_namespace(machine, root):
    machine.update(root=root, links={"can0": "can0_1000k"})
    plan = hil.plan_bus("auto", "can0")
    assert (plan.iface, plan.namespace, plan.unshare, plan.own_bus, plan.lcm_isolated) == ("can0", "host", (), False,
                                                                                          False)
    assert "1000 kbit/s" in plan.why


@pytest.mark.parametrize("recording, words", [
    ("can0_500k", "runs at 500000 bit/s"), ("can0_1000k_busoff", "is bus-off"), ("can0_1000k_down", "is down"),
    ("can0_no_bitrate", "has no bit rate set")])
def test_iface_refuses_a_wrong_bit_rate_bus_off_or_down_controller(machine, recording, words):
    machine.update(links={"can0": recording})
    with pytest.raises(hil.NoBus, match=words):
        hil.plan_bus("auto", "can0")


def test_iface_that_does_not_exist_or_with_the_vm_is_refused(machine):
    with pytest.raises(hil.NoBus, match="no interface can7 here"):
        hil.plan_bus("auto", "can7")
    with pytest.raises(hil.NoBus, match="not with --transport vm"):
        hil.plan_bus("vm", "can0")


def test_cli_exits_2_with_one_line_when_there_is_no_bus(machine, capsys):
    machine.update(vcan_module=False, vcan0=None)
    assert hil.main(["--model", "A", "--kp", "200", "--ts", "0.15"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("trunk hil: error: no vcan0 here")


def test_cli_exits_2_with_the_fix_on_one_line_for_a_controller_with_no_bit_rate(machine, capsys):
    machine.update(links={"can0": "can0_no_bitrate"})
    assert hil.main(["--model", "A", "--kp", "200", "--ts", "0.15", "--iface", "can0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("trunk hil: error: can0 has no bit rate set"), err
    assert err[0].endswith("sudo ip link set can0 up type can bitrate 1000000 restart-ms 100"), err


def test_channel_is_the_python_can_name_of_iface():
    p = hil.build_parser()
    assert p.parse_args(["--ts", "1", "-c", "can0"]).iface == "can0"
    assert p.parse_args(["--ts", "1", "--channel", "can1"]).iface == "can1"
    assert p.parse_args(["--ts", "1", "--iface", "vcan1"]).iface == "vcan1"


def test_the_lockstep_wait_is_chosen_in_one_place():
    from trunk_tools.hil.scenarios.transition import (EMULATED_LOCKSTEP_WAIT_MS, TURNS_LOCKSTEP_WAIT_MS,
                                                      lockstep_wait_ms)
    # Natively the twin's own default (500 ms) tells a dead firmware; emulation and turn frames wait longer.
    assert lockstep_wait_ms(turns=False, emulated=False) is None
    assert lockstep_wait_ms(turns=False, emulated=True) == EMULATED_LOCKSTEP_WAIT_MS
    assert lockstep_wait_ms(turns=True, emulated=False) == TURNS_LOCKSTEP_WAIT_MS
    assert lockstep_wait_ms(turns=True, emulated=True) == TURNS_LOCKSTEP_WAIT_MS
    assert TURNS_LOCKSTEP_WAIT_MS >= EMULATED_LOCKSTEP_WAIT_MS > 500
