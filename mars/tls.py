"""TLS for ``mars serve``: browsers offer WebXR (the headset page) only to a secure origin, so a headset on the
field network needs ``https://``. Either the operator's own certificate and key (``--tls-cert``/``--tls-key``),
or a self-signed one made at start (``--tls-self-signed``) for the server's addresses: the headset's browser then
asks once to accept it, and the printed SHA-256 fingerprint lets the person check it is this server's.
"""

from __future__ import annotations

import datetime
import hashlib
import ipaddress
import socket
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True, slots=True)
class TlsFiles:
    cert: Path
    key: Path

    def fingerprint(self) -> str:
        """SHA-256 of the certificate (DER), as browsers show it: ``AB:CD:...``."""
        from cryptography import x509
        from cryptography.hazmat.primitives.serialization import Encoding

        der = x509.load_pem_x509_certificate(self.cert.read_bytes()).public_bytes(Encoding.DER)
        digest = hashlib.sha256(der).hexdigest().upper()
        return ":".join(digest[i:i + 2] for i in range(0, len(digest), 2))


def _names(host: str) -> tuple[list[str], list[str]]:
    """DNS names and IP addresses the certificate should cover for a server bound to ``host``."""
    dns = {"localhost", socket.gethostname()}
    ips = {"127.0.0.1", "::1"}
    if host not in ("0.0.0.0", "::", ""):
        try:
            ipaddress.ip_address(host)
            ips.add(host)
        except ValueError:
            dns.add(host)
    else:
        try:
            ips.update(str(info[4][0]) for info in socket.getaddrinfo(socket.gethostname(), None))
        except OSError:
            pass
    return sorted(dns), sorted(ips)


def self_signed(folder: Path, host: str, *, days: int = 30) -> TlsFiles:
    """A new key and a self-signed certificate for ``host`` (and localhost) in ``folder`` (key file mode 0600)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    dns, ips = _names(host)
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"MARS field server {socket.gethostname()}")])
    now = datetime.datetime.now(datetime.UTC)
    alt = [x509.DNSName(d) for d in dns] + [x509.IPAddress(ipaddress.ip_address(i)) for i in ips]
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
            .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.SubjectAlternativeName(alt), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .sign(key, hashes.SHA256()))
    folder.mkdir(parents=True, exist_ok=True)
    files = TlsFiles(folder / "mars-serve.crt", folder / "mars-serve.key")
    files.key.touch(mode=0o600)
    files.key.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                            serialization.NoEncryption()))
    files.cert.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return files


def check_files(cert: str, key: str) -> TlsFiles:
    """The operator's certificate and key, checked to load together; raises ``ValueError`` saying what is wrong."""
    import ssl

    files = TlsFiles(Path(cert), Path(key))
    for what, path in (("--tls-cert", files.cert), ("--tls-key", files.key)):
        if not path.is_file():
            raise ValueError(f"{what}: no such file: {path}")
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        context.load_cert_chain(str(files.cert), str(files.key))
    except (ssl.SSLError, OSError) as exc:
        raise ValueError(f"--tls-cert/--tls-key: cannot be used together: {exc}") from None
    return files
