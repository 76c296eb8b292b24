"""Writes can_protocol/auth_vectors.json: AES-128-CMAC vectors and HOST_AUTH frames, with the host's library
(`cryptography`, through trunk_can_protocol.secoc) as the oracle of the firmware's own CMAC.

    .venv/bin/python can_protocol/make_auth_vectors.py            # refuses to overwrite
    .venv/bin/python can_protocol/make_auth_vectors.py --force

RFC 4493's four examples are checked against the RFC's published MACs first; the other vectors (every
message length 0..64, keys and messages from a fixed-seed generator, and HOST_AUTH frames for protocol
cases) are the library's answers.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
from pathlib import Path

from trunk_can_protocol import secoc

OUT = Path(__file__).with_name("auth_vectors.json")

RFC4493_KEY = "2b7e151628aed2a6abf7158809cf4f3c"
RFC4493_MSG = ("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
               "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710")
RFC4493 = [(0, "bb1d6929e95937287fa37d129b756746"), (16, "070a16b46b4d4144f79bdd9dd04a287c"),
           (40, "dfa66747de9ae63030ca32611497c827"), (64, "51f0bebf7e3b9d92fc49741779363cfe")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--force", action="store_true", help="overwrite the existing file")
    args = ap.parse_args()
    if OUT.exists() and not args.force:
        print(f"make_auth_vectors: {OUT} exists (changing the vectors is deliberate: --force)", file=sys.stderr)
        return 1
    key = bytes.fromhex(RFC4493_KEY)
    msg = bytes.fromhex(RFC4493_MSG)
    cmac = []
    for n, want in RFC4493:
        got = secoc.aes_cmac(key, msg[:n]).hex()
        if got != want:
            print(f"make_auth_vectors: the library disagrees with RFC 4493 at length {n}", file=sys.stderr)
            return 1
        cmac.append({"key": RFC4493_KEY, "msg": msg[:n].hex(), "mac": want, "source": "RFC 4493"})
    rng = random.Random(4493)
    for n in range(65):
        k = bytes(rng.getrandbits(8) for _ in range(16))
        m = bytes(rng.getrandbits(8) for _ in range(n))
        cmac.append({"key": k.hex(), "msg": m.hex(), "mac": secoc.aes_cmac(k, m).hex(), "source": "cryptography"})
    frames = []
    for i in range(24):
        k = secoc.TEST_KEY if i < 8 else bytes(rng.getrandbits(8) for _ in range(16))
        cmd = bytes(rng.getrandbits(8) for _ in range(8))
        nonce = rng.choice([0, 1, secoc.NONCE_MAX, rng.getrandbits(32)])
        fresh = rng.choice([1, 2, secoc.FRESHNESS_MAX, rng.getrandbits(24)])
        frames.append({"key": k.hex(), "host_cmd": cmd.hex(), "nonce": nonce, "freshness": fresh,
                       "mac_input": secoc.mac_input(cmd, nonce, fresh).hex(),
                       "host_auth": secoc.host_auth_payload(k, cmd, nonce, fresh).hex()})
    doc = {"description": "AES-128-CMAC (RFC 4493) and HOST_AUTH vectors; written by make_auth_vectors.py "
                          "with the cryptography package as the oracle",
           "cmac": cmac, "host_auth": frames}
    fd, tmp = tempfile.mkstemp(dir=OUT.parent, prefix=".auth_vectors.")
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    os.replace(tmp, OUT)
    print(f"make_auth_vectors: wrote {OUT} ({len(cmac)} CMAC, {len(frames)} HOST_AUTH vectors)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
