"""Authenticated host commands (SecOC style), the host's side; the firmware's is firmware/app/command_authenticator.

An Arm, Start or ResetFaults HOST_CMD is followed by a HOST_AUTH frame (the DBC): a freshness counter and
a MAC truncated to 40 bits. The freshness value is the firmware's per-boot random nonce (announced in
FW_AUTH) and the host's counter under that nonce, so it never repeats across boots; the firmware accepts a
counter only if it exceeds the last it accepted this boot (FW_AUTH.Freshness), so a replay of the same boot
is refused. A host (re)synchronises from FW_AUTH alone: next counter = FW_AUTH.Freshness + 1.

MAC = the first 5 bytes of AES-128-CMAC(key, data), with
    data = HOST_CMD's id (2 bytes, big endian) | HOST_CMD's 8 bytes | nonce (4, big endian) | counter (3, big endian).

The CMAC is the `cryptography` package's (OpenSSL); it is the oracle of the firmware's own CMAC tests.
"""
from __future__ import annotations

from cryptography.hazmat.primitives.ciphers.algorithms import AES
from cryptography.hazmat.primitives.cmac import CMAC

HOST_CMD_ID = 0x0A0
KEY_BYTES = 16
MAC_BYTES = 5
FRESHNESS_MAX = (1 << 24) - 1
NONCE_MAX = (1 << 32) - 1

# The published test key of SIL, HIL and PIL (RFC 4493's example key): never a robot's key. The firmware
# reports in FW_AUTH.TestKey whether it carries this one.
TEST_KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")


def aes_cmac(key: bytes, data: bytes) -> bytes:
    """The full 16-byte AES-128-CMAC (RFC 4493) of data."""
    if len(key) != KEY_BYTES:
        raise ValueError(f"an AES-128 key is {KEY_BYTES} bytes, got {len(key)}")
    c = CMAC(AES(key))
    c.update(data)
    return c.finalize()


def mac_input(host_cmd: bytes, nonce: int, freshness: int) -> bytes:
    """The bytes the MAC covers (see the module's text)."""
    if len(host_cmd) != 8:
        raise ValueError(f"HOST_CMD has 8 bytes, got {len(host_cmd)}")
    if not 0 <= nonce <= NONCE_MAX:
        raise ValueError(f"the boot nonce is 32 bits, got {nonce}")
    if not 0 <= freshness <= FRESHNESS_MAX:
        raise ValueError(f"the freshness counter is 24 bits, got {freshness}")
    return (HOST_CMD_ID.to_bytes(2, "big") + bytes(host_cmd) + nonce.to_bytes(4, "big") +
            freshness.to_bytes(3, "big"))


def host_auth_payload(key: bytes, host_cmd: bytes, nonce: int, freshness: int) -> bytes:
    """HOST_AUTH's 8 bytes: freshness (24 bits, little endian, as the DBC packs it), then MAC bytes 0..4."""
    mac = aes_cmac(key, mac_input(host_cmd, nonce, freshness))[:MAC_BYTES]
    return freshness.to_bytes(3, "little") + mac


class FreshnessState:
    """The host's freshness for one firmware: resynchronised from each FW_AUTH it hears.

    `next()` gives the counter for the next authenticated command; a new nonce (the firmware rebooted) or a
    firmware counter ahead of ours (another host of the same robot, or our own restart) moves us on, so
    neither side's reboot locks the operator out.
    """

    def __init__(self) -> None:
        self.nonce: int | None = None
        self.counter = 0

    def observe(self, nonce: int, firmware_counter: int) -> None:
        if nonce != self.nonce:
            self.nonce, self.counter = nonce, firmware_counter
        else:
            self.counter = max(self.counter, firmware_counter)

    def next(self) -> int:
        if self.nonce is None:
            raise RuntimeError("no FW_AUTH heard yet: the firmware's boot nonce is unknown")
        if self.counter >= FRESHNESS_MAX:
            raise RuntimeError("the freshness counter of this boot is used up: restart the firmware")
        self.counter += 1
        return self.counter
