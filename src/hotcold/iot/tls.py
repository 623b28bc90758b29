"""Optional HTTPS for the node, the Biospace and the relay (uvicorn's TLS), and a deployment CA.

* Servers: ``--tls-cert FILE --tls-key FILE`` (PEM; the key unencrypted, mode 0600). They go
  together; :func:`server_options` loads them once before anything is written, so a bad file
  is one line naming its option, and returns uvicorn's ``ssl_certfile``/``ssl_keyfile``.
* Clients (relay, a Biospace's Biobots, its federation and challenges, ``hotcold client``,
  the robot's ``node:`` RSSI source): ``--tls-ca FILE`` is the deployment's CA certificate;
  :func:`client_verify` turns it into an :class:`ssl.SSLContext` that trusts that CA only and
  checks the server's name (a DNS name or IP address in its certificate). Without one, an
  ``https://`` URL is checked against the system's CAs (httpx's default).
* ``hotcold keys tls --out DIR --name node --name biospace=10.0.0.2,bio.lan`` makes
  ``DIR/ca.crt`` (and ``ca.key``, keep it offline) and a certificate and key per name, for
  the name itself, ``localhost``, ``127.0.0.1`` and any hosts given after ``=``
  (:func:`make_deployment`; needs the ``cryptography`` package, in the ``iot`` extra).
"""

from __future__ import annotations

import contextlib
import datetime
import ipaddress
import ssl
from pathlib import Path

from hotcold.errors import ConfigError
from hotcold.iot.files import PRIVATE, remove_quietly, write_file

PUBLIC = 0o644  # certificates: public (the umask may take bits away)

__all__ = ["client_verify", "make_deployment", "parse_cert_name", "server_options"]

DEFAULT_HOSTS = ("localhost", "127.0.0.1")
CA_DAYS = 3650
CERT_DAYS = 825


def _readable(path: Path, option: str) -> Path:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{option}: {path} is not a file")
    return path


def server_options(cert: Path | None, key: Path | None) -> dict:
    """uvicorn's TLS options for ``--tls-cert``/``--tls-key`` ({} when neither is given)."""
    if cert is None and key is None:
        return {}
    if cert is None or key is None:
        raise ConfigError("--tls-cert and --tls-key go together")
    cert, key = _readable(cert, "--tls-cert"), _readable(key, "--tls-key")
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        context.load_cert_chain(cert, key)
    except (ssl.SSLError, OSError, ValueError) as exc:
        raise ConfigError(
            f"--tls-cert/--tls-key: {cert} and {key} are not a PEM certificate and its "
            f"unencrypted key ({getattr(exc, 'reason', None) or exc})"
        ) from None
    return {"ssl_certfile": str(cert), "ssl_keyfile": str(key)}


def client_verify(ca: Path | None) -> ssl.SSLContext | bool:
    """What httpx's ``verify=`` takes: a context trusting ``ca`` only, or True (system CAs)."""
    if ca is None:
        return True
    ca = _readable(ca, "--tls-ca")
    context = ssl.create_default_context(ssl.Purpose.SERVER_AUTH)
    try:
        context.load_verify_locations(cafile=str(ca))
    except (ssl.SSLError, OSError, ValueError) as exc:
        raise ConfigError(
            f"--tls-ca: {ca} is not a PEM CA certificate ({getattr(exc, 'reason', None) or exc})"
        ) from None
    return context


def parse_cert_name(text: str) -> tuple[str, tuple[str, ...]]:
    """``NAME`` or ``NAME=HOST,HOST`` -> (name, hosts); hosts are DNS names or IP addresses."""
    name, _, rest = text.partition("=")
    hosts = tuple(h.strip() for h in rest.split(",") if h.strip())
    ok = name and all(c.isalnum() or c in "-_." for c in name) and not name.startswith(".")
    if not ok or any(not all(c.isalnum() or c in "-.:" for c in h) for h in hosts):
        raise ConfigError(
            f"--name: {text!r} is not NAME or NAME=HOST,HOST (letters, digits, '-', '_', '.')"
        )
    return name, hosts


def _san(hosts):
    from cryptography import x509

    out, seen = [], set()
    for host in hosts:
        if host in seen:
            continue
        seen.add(host)
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            out.append(x509.DNSName(host))
    return x509.SubjectAlternativeName(out)


def make_deployment(out: Path, names: list[str]) -> list[Path]:
    """Create ``out/ca.crt``, ``out/ca.key`` and ``out/NAME.crt``, ``out/NAME.key`` per name
    (keys 0600, created exclusively: nothing is overwritten). Returns the files written."""
    try:
        from cryptography import x509
        from cryptography.hazmat.primitives import hashes, serialization
        from cryptography.hazmat.primitives.asymmetric import ec
        from cryptography.x509.oid import NameOID
    except ImportError:
        raise ConfigError(
            "keys tls needs the 'cryptography' package (pip install 'hotcold[iot]')"
        ) from None
    parsed = [parse_cert_name(n) for n in names]
    if not parsed:
        raise ConfigError("--name: give at least one (e.g. --name node --name biospace)")
    if len({n for n, _ in parsed}) != len(parsed) or "ca" in {n for n, _ in parsed}:
        raise ConfigError("--name: names must differ and not be 'ca'")
    out = Path(out)
    targets = [out / "ca.crt", out / "ca.key"]
    targets += [out / f"{n}.{ext}" for n, _ in parsed for ext in ("crt", "key")]
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} is not a directory")
    existing = [str(p) for p in targets if p.exists()]
    if existing:
        raise ConfigError(f"--out: {existing[0]} exists (nothing was written)")
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)

    def pem_key(key) -> str:
        return key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        ).decode()

    def pem_cert(cert) -> str:
        return cert.public_bytes(serialization.Encoding.PEM).decode()

    now = datetime.datetime.now(datetime.UTC) - datetime.timedelta(minutes=5)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "hotcold deployment CA")])
    ca_cert = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now)
        .not_valid_after(now + datetime.timedelta(days=CA_DAYS))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(False, False, False, False, False, True, True, False, False),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(ca_key.public_key()), False)
        .sign(ca_key, hashes.SHA256())
    )
    written: list[Path] = []

    def put(path: Path, text: str, mode: int) -> None:
        write_file(path, text, mode=mode, exclusive=True)
        written.append(path)

    try:
        _issue(out, parsed, ca_key, ca_cert, ca_name, now, put, pem_key, pem_cert)
    except BaseException:  # e.g. a full disk: what this call wrote goes, the rest is untouched
        remove_quietly(*written)
        if made:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    return written


def _issue(out, parsed, ca_key, ca_cert, ca_name, now, put, pem_key, pem_cert) -> None:
    """Write the CA's files and issue and write a certificate and key per name."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    put(out / "ca.key", pem_key(ca_key), PRIVATE)
    put(out / "ca.crt", pem_cert(ca_cert), PUBLIC)
    for name, hosts in parsed:
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (
            x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
            .issuer_name(ca_name)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now)
            .not_valid_after(now + datetime.timedelta(days=CERT_DAYS))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(_san((name, *DEFAULT_HOSTS, *hosts)), critical=False)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), False)
            .add_extension(
                x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), False
            )
            .sign(ca_key, hashes.SHA256())
        )
        put(out / f"{name}.key", pem_key(key), PRIVATE)
        put(out / f"{name}.crt", pem_cert(cert), PUBLIC)
