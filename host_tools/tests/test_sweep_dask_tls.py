"""Issue 20's other door, Dask: a sweep's client of a scheduler that requires TLS gets one clear line (exit
2) when it has no certificates, not dask's raw TypeError; with the certificates in dask's configuration it
connects. A local TLS scheduler (`dask scheduler --protocol tls`) with a throwaway CA and certificate made
here with `cryptography`."""
from __future__ import annotations

import datetime
import ipaddress
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

import cli_walk
from trunk_tools.sweep.executors import connect
from trunk_tools.sweep.grid import SweepError

SWEEP = ["--model", "A", "--kp", "200", "--ts", "0.15", "--settle", "0.2", "--hold", "0.1", "--no-progress"]


def make_certs(d: Path) -> dict[str, Path]:
    """A CA and one certificate it signed for localhost / 127.0.0.1 (the scheduler's and the client's)."""
    now = datetime.datetime.now(datetime.timezone.utc)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "trunk test CA")])
    ca = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name).public_key(ca_key.public_key())
          .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=5))
          .not_valid_after(now + datetime.timedelta(hours=2))
          .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True).sign(ca_key, hashes.SHA256()))
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (x509.CertificateBuilder().subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "localhost")]))
            .issuer_name(ca_name).public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5)).not_valid_after(now + datetime.timedelta(hours=2))
            .add_extension(x509.SubjectAlternativeName([x509.DNSName("localhost"),
                                                        x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]), critical=False)
            .sign(ca_key, hashes.SHA256()))
    files = {"ca": d / "ca.pem", "cert": d / "cert.pem", "key": d / "key.pem"}
    files["ca"].write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    files["cert"].write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    files["key"].write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                               serialization.NoEncryption()))
    files["key"].chmod(0o600)
    return files


@pytest.fixture(scope="module")
def tls_scheduler(tmp_path_factory):
    d = tmp_path_factory.mktemp("tls")
    certs = make_certs(d)
    log = d / "scheduler.log"
    with open(log, "w") as f:
        p = subprocess.Popen([str(Path(sys.executable).parent / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                              "--protocol", "tls", "--tls-ca-file", str(certs["ca"]), "--tls-cert", str(certs["cert"]),
                              "--tls-key", str(certs["key"]), "--no-dashboard"], stdout=f, stderr=subprocess.STDOUT)
    try:
        end = time.monotonic() + 60
        address = None
        while address is None and time.monotonic() < end and p.poll() is None:
            time.sleep(0.2)
            m = re.search(r"Scheduler at:\s+(tls://[0-9.]+:\d+)", log.read_text())
            address = m.group(1) if m else None
        assert address, log.read_text()[-2000:]
        yield address, certs
    finally:
        p.terminate()
        p.wait(10)


def tls_env(certs: dict[str, Path]) -> dict[str, str]:
    return {"DASK_DISTRIBUTED__COMM__TLS__CA_FILE": str(certs["ca"]),
            "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": str(certs["cert"]),
            "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": str(certs["key"])}


def test_a_sweep_without_certificates_gets_one_line_not_daskes_type_error(tls_scheduler, build_dir, tmp_path):
    address, _ = tls_scheduler
    r = cli_walk.run(cli_walk.commands()["sweep"], [*SWEEP, "--db", str(tmp_path / "s.sqlite"), "--scheduler", address],
                     build_dir, timeout=120)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "TypeError" not in r.stderr and "ssl_context" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert f"the scheduler {address} requires TLS and this client has no certificates" in last
    assert "distributed.comm.tls.client.cert" in last


def test_a_plain_tcp_address_of_the_tls_scheduler_says_how_to_reach_it(tls_scheduler):
    address, _ = tls_scheduler
    with pytest.raises(SweepError, match="tls://HOST:PORT"):
        connect(address.replace("tls://", "tcp://"))


def test_a_client_with_the_certificates_in_daskes_configuration_connects(tls_scheduler, monkeypatch):
    import dask.config
    address, certs = tls_scheduler
    with dask.config.set({"distributed.comm.tls.ca-file": str(certs["ca"]),
                          "distributed.comm.tls.client.cert": str(certs["cert"]),
                          "distributed.comm.tls.client.key": str(certs["key"])}):
        client = connect(address)
        try:
            assert client.scheduler_info()["address"] == address
        finally:
            client.close()
    # The same through the environment, as a user sets it, from the sweep's own process.
    r = subprocess.run([sys.executable, "-c", "from trunk_tools.sweep.executors import connect; "
                        f"c = connect({address!r}); print(c.scheduler_info()['address']); c.close()"],
                       capture_output=True, text=True, timeout=120, env={**cli_walk.child_env(), **tls_env(certs)})
    assert r.returncode == 0 and r.stdout.strip() == address, r.stderr[-2000:]
