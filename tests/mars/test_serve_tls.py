"""``mars serve`` over HTTPS: a headset's browser offers WebXR only to a secure origin, so the headset page must be
reachable as ``https://`` on the field network (self-signed at start, or the operator's own certificate)."""

from __future__ import annotations

import os
import re
import ssl
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from mars.tls import self_signed

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]  # mars serve starts in up to 120 s under load
ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "MARS_OPERATOR_TOKEN": "op-token-for-tls-tests", "MARS_VIEWER_TOKEN": "viewer-token-for-tls"}


def _serve(tmp_path: Path, *tls: str) -> tuple[subprocess.Popen[str], str, str]:
    log = tmp_path / "serve.log"
    with log.open("w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(tmp_path / "t.db"),
                                 *tls], cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=err, text=True)
    deadline = time.monotonic() + 120  # a hang bound on a loaded machine, not a speed check
    while time.monotonic() < deadline:
        text = log.read_text()
        found = re.search(r"listening on (https://\S+)", text)
        if found and "HTTPS certificate" in text:
            return proc, found.group(1), text
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    proc.kill()
    proc.wait(timeout=10)
    raise AssertionError(f"mars serve did not start over HTTPS:\n{log.read_text()[-2000:]}")


def _stop(proc: subprocess.Popen[str]) -> None:
    proc.terminate()
    proc.wait(timeout=30)


def test_self_signed_https_serves_the_headset_page_and_prints_the_fingerprint(tmp_path: Path) -> None:
    proc, url, text = _serve(tmp_path, "--tls-self-signed")
    try:
        cert_path = Path(re.search(r"HTTPS certificate (\S+) ", text).group(1))  # type: ignore[union-attr]
        fingerprint = re.search(r"SHA-256 ([0-9A-F:]{95})", text)
        assert fingerprint is not None
        context = ssl.create_default_context(cafile=str(cert_path))  # trust exactly this certificate
        with httpx.Client(base_url=url, verify=context, timeout=30) as http:
            assert http.get("/api/v1/health").json()["status"] == "ok"
            page = http.get("/xr/")
            assert page.status_code == 200 and "<html" in page.text.lower()
        with pytest.raises(httpx.ConnectError):  # a client that trusts the system's CAs only refuses it
            httpx.get(f"{url}/api/v1/health", timeout=30)
        assert "headset (WebXR) https://" in text
    finally:
        _stop(proc)
    assert not cert_path.exists()  # the self-signed pair lived as long as the server


def test_the_operators_own_certificate_and_bad_tls_options(tmp_path: Path) -> None:
    files = self_signed(tmp_path / "own", "127.0.0.1")
    proc, url, _ = _serve(tmp_path, "--tls-cert", str(files.cert), "--tls-key", str(files.key))
    try:
        context = ssl.create_default_context(cafile=str(files.cert))
        assert httpx.get(f"{url}/api/v1/health", verify=context, timeout=30).status_code == 200
    finally:
        _stop(proc)
    for args, message in ((["--tls-cert", str(files.cert)], "go together"),
                          (["--tls-cert", str(files.key), "--tls-key", str(files.key)], "cannot be used together"),
                          (["--tls-self-signed", "--tls-key", str(files.key)], "exclude each other"),
                          (["--tls-cert", str(tmp_path / "no.crt"), "--tls-key", str(files.key)], "no such file")):
        done = subprocess.run([sys.executable, "-m", "mars", "serve", "--port", "0", "--db",
                               str(tmp_path / "bad.db"), *args], cwd=ROOT, env=ENV, capture_output=True, text=True,
                              timeout=120, check=False)
        assert done.returncode == 2 and message in done.stderr, (args, done.stderr)


def test_the_socket_listens_before_the_server_runs() -> None:
    """``mars serve`` prints "listening on" before uvicorn starts: a client that connects at once must wait in the
    backlog, not be refused (this test's two HTTPS tests were refused that way on a loaded machine)."""
    import socket

    from mars.composition import listen

    sock = listen("127.0.0.1", 0)
    try:
        with socket.create_connection(sock.getsockname()[:2], timeout=5):
            pass  # accepted by the kernel: nobody has called accept() yet
    finally:
        sock.close()
