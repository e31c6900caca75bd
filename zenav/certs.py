"""``zenav certs``: the keys of a split deployment (robot and laptop), made with ``cryptography``.

One private certificate authority signs one certificate per identity. The robot's Zenoh router
listens on TLS with client certificates required (mutual TLS) and trusts only this CA; its
access-control list then names which identity (certificate common name) may do what. Files, in
``DIR`` (default ``certs/``, git-ignored): ``ca.pem`` (and ``ca.key``: keep it off the robot),
``<name>.pem`` and ``<name>.key`` per identity. Private keys are written with mode 0600.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
from dataclasses import dataclass, field
from pathlib import Path

from zenav.config import ROOT, load


@dataclass(frozen=True)
class CertsConfig:
    """out: where the files go. days: validity [days]. key_size: RSA bits. ca_name: the CA's
    common name. identities: certificate common names to issue (the robot's services and
    router share ``robot``; the laptop's router is ``laptop``). hosts: names and addresses the
    robot's certificate is valid for (the laptop checks it when it connects)."""

    out: str = "certs"
    days: int = 365
    key_size: int = 2048
    ca_name: str = "zenav-ca"
    identities: list[str] = field(default_factory=lambda: ["robot", "laptop"])
    hosts: list[str] = field(default_factory=lambda: ["localhost", "127.0.0.1"])


def load_certs_config(path: str = "config/certs.yaml") -> CertsConfig:
    return load(CertsConfig, ROOT / path)


def _write(path: Path, data: bytes, private: bool) -> None:
    """Write atomically; private files are created 0600 from the start."""
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600 if private else 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    tmp.replace(path)


def _san(hosts: list[str]) -> list[object]:
    from cryptography import x509

    out: list[object] = []
    for h in hosts:
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            out.append(x509.DNSName(h))
    return out


def make_certs(cfg: CertsConfig, out: Path | None = None, force: bool = False) -> list[Path]:
    """Create the CA (or reuse the one in ``out``) and one key + certificate per identity.

    Returns the files written. Raises FileExistsError for an identity whose files exist
    unless ``force``.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import rsa
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    d = out or ROOT / cfg.out
    d.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.UTC)
    until = now + datetime.timedelta(days=cfg.days)
    written: list[Path] = []

    def key_pem(k: rsa.RSAPrivateKey) -> bytes:
        return k.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )

    ca_key_path, ca_path = d / "ca.key", d / "ca.pem"
    if ca_key_path.exists() and ca_path.exists():
        ca_key = serialization.load_pem_private_key(ca_key_path.read_bytes(), None)
        ca = x509.load_pem_x509_certificate(ca_path.read_bytes())
        if not isinstance(ca_key, rsa.RSAPrivateKey):
            raise ValueError(f"{ca_key_path}: not an RSA key")
    else:
        ca_key = rsa.generate_private_key(public_exponent=65537, key_size=cfg.key_size)
        name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cfg.ca_name)])
        ca = (
            x509.CertificateBuilder()
            .subject_name(name)
            .issuer_name(name)
            .public_key(ca_key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now)
            .not_valid_after(until)
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(
                x509.KeyUsage(
                    digital_signature=True,
                    content_commitment=False,
                    key_encipherment=False,
                    data_encipherment=False,
                    key_agreement=False,
                    key_cert_sign=True,
                    crl_sign=True,
                    encipher_only=False,
                    decipher_only=False,
                ),
                critical=True,
            )
            .sign(ca_key, hashes.SHA256())
        )
        _write(ca_key_path, key_pem(ca_key), private=True)
        _write(ca_path, ca.public_bytes(serialization.Encoding.PEM), private=False)
        written += [ca_key_path, ca_path]

    for ident in cfg.identities:
        kp, cp = d / f"{ident}.key", d / f"{ident}.pem"
        if (kp.exists() or cp.exists()) and not force:
            raise FileExistsError(f"{cp} exists (use --force to replace it)")
        key = rsa.generate_private_key(public_exponent=65537, key_size=cfg.key_size)
        cert = (
            x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, ident)]))
            .issuer_name(ca.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now)
            .not_valid_after(until)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.SubjectAlternativeName(_san([ident, *cfg.hosts])), critical=False)  # type: ignore[arg-type]
            .add_extension(
                x509.ExtendedKeyUsage(
                    [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
                ),
                critical=False,
            )
            .sign(ca_key, hashes.SHA256())
        )
        _write(kp, key_pem(key), private=True)
        _write(cp, cert.public_bytes(serialization.Encoding.PEM), private=False)
        written += [kp, cp]
    return written
