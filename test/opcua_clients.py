"""SCADA's side of the site's OPC UA server in tests: a real asyncua client with a
certificate of its own, connected over a Basic256Sha256 secure channel.
"""

from __future__ import annotations

import contextlib
import dataclasses
import socket
from collections.abc import AsyncIterator
from pathlib import Path

from asyncua import ua
from asyncua.client.client import Client
from asyncua.crypto import cert_gen
from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
from cryptography import x509
from cryptography.hazmat.primitives.serialization import Encoding
from cryptography.x509.oid import ExtendedKeyUsageOID

SIGN_AND_ENCRYPT = ua.MessageSecurityMode.SignAndEncrypt
SIGN = ua.MessageSecurityMode.Sign


@dataclasses.dataclass(frozen=True)
class ClientIdentity:
    """A client application's certificate (DER) and key (PEM) files and its URI."""

    certificate: Path
    private_key: Path
    uri: str

    def trust(self, trusted: Path) -> None:
        """Put its certificate into a server's trust list directory."""
        trusted.mkdir(parents=True, exist_ok=True)
        (trusted / self.certificate.name).write_bytes(self.certificate.read_bytes())


def client_identity(directory: Path, name: str) -> ClientIdentity:
    """A new self-signed client certificate for ``urn:scada:<name>`` in ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    uri = f"urn:scada:{name}"
    key = cert_gen.generate_private_key()
    certificate = cert_gen.generate_self_signed_app_certificate(
        key,
        uri,
        {"commonName": f"scada {name}"},
        [x509.UniformResourceIdentifier(uri), x509.DNSName(socket.gethostname())],
        extended=[ExtendedKeyUsageOID.CLIENT_AUTH],
        days=30,
    )
    identity = ClientIdentity(directory / f"{name}.der", directory / f"{name}.pem", uri)
    identity.certificate.write_bytes(certificate.public_bytes(Encoding.DER))
    identity.private_key.write_bytes(cert_gen.dump_private_key_as_pem(key))
    return identity


@contextlib.asynccontextmanager
async def connected(
    url: str,
    identity: ClientIdentity,
    *,
    mode: ua.MessageSecurityMode = SIGN_AND_ENCRYPT,
    as_user: bool = True,
) -> AsyncIterator[Client]:
    """A session with the server at ``url`` on a secure channel in ``mode`` with
    ``identity``'s certificate; its user identity is that certificate too (``as_user``), or
    none (anonymous).
    """
    client = Client(url, timeout=5.0)
    client.application_uri = identity.uri
    await client.set_security(
        SecurityPolicyBasic256Sha256,
        str(identity.certificate),
        str(identity.private_key),
        mode=mode,
    )
    if as_user:
        await client.load_client_certificate(str(identity.certificate))
        await client.load_private_key(identity.private_key)
    async with client:
        yield client
