"""Where and how the site's OPC UA server listens, and the files its security rests on (no
asyncua here: a site without the OPC UA server never loads it).

The files follow the usual OPC UA PKI layout under ``state_directory``: ``own/`` holds the
server's certificate and private key (made on first start unless ``certificate`` and
``private_key`` name others), ``trusted/`` the client certificates it trusts, and
``rejected/`` the certificates of clients it refused, for an operator to inspect and move to
``trusted/``.
"""

from __future__ import annotations

import dataclasses
import ipaddress
from pathlib import Path

from pipe_conveyor_monitor.core.settings import setting

__all__ = ["OpcUaPaths", "OpcUaSettings", "OpcUaSettingsError"]


class OpcUaSettingsError(ValueError):
    """Settings the OPC UA server cannot run with: the reason, starting with the setting's
    name.
    """


@dataclasses.dataclass(frozen=True)
class OpcUaPaths:
    """The server's files: its certificate (DER) and key (PEM), the trusted and the rejected
    client certificates' directories.
    """

    certificate: Path
    private_key: Path
    trusted: Path
    rejected: Path
    created: bool
    """Whether the certificate and key are the server's own, made in ``own/`` if missing."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class OpcUaSettings:
    """The endpoint, the files and who may connect."""

    address: str = setting(
        "127.0.0.1",
        "IP address to listen on (127.0.0.1: this machine only; the plant network "
        "interface's address lets SCADA in)",
        read_only=True,
    )
    port: int = setting(4840, "TCP port (4840: OPC UA's)", "1", 1, 65535, read_only=True)
    state_directory: str = setting(
        "state/opcua",
        "directory of the server's PKI: own/ (its certificate and key, made on first "
        "start), trusted/ (client certificates it trusts), rejected/ (clients refused)",
        read_only=True,
    )
    certificate: str = setting(
        "",
        "the server's certificate (DER or PEM) instead of its own in own/ (with private_key)",
        read_only=True,
    )
    private_key: str = setting("", "the private key (PEM) of the given certificate", read_only=True)
    allow_anonymous: bool = setting(
        False,
        "let a client with a trusted certificate open a session without a user identity "
        "(anonymous); off: its certificate is its identity",
        read_only=True,
    )
    application_uri: str = setting(
        "urn:pipe_conveyor_monitor:site",
        "the server's application URI (in its certificate; clients may check it)",
        read_only=True,
    )
    retry_s: float = 5.0
    """Delay between attempts to listen while the address cannot be bound."""

    def __post_init__(self) -> None:
        try:
            ipaddress.ip_address(self.address)
        except ValueError:
            raise OpcUaSettingsError(
                f"address = {self.address!r} is not an IP address (one of this machine's, "
                "e.g. 127.0.0.1)"
            ) from None
        if bool(self.certificate) != bool(self.private_key):
            raise OpcUaSettingsError(
                "certificate and private_key go together: give both, or neither for the "
                "server's own"
            )
        if not self.state_directory:
            raise OpcUaSettingsError("state_directory is empty: the server keeps its PKI there")

    @property
    def endpoint(self) -> str:
        """The endpoint URL clients connect to."""
        host = f"[{self.address}]" if ":" in self.address else self.address
        return f"opc.tcp://{host}:{self.port}/"

    def paths(self) -> OpcUaPaths:
        """Where the server's files are."""
        root = Path(self.state_directory)
        given = bool(self.certificate)
        return OpcUaPaths(
            certificate=Path(self.certificate) if given else root / "own" / "certificate.der",
            private_key=Path(self.private_key) if given else root / "own" / "private_key.pem",
            trusted=root / "trusted",
            rejected=root / "rejected",
            created=not given,
        )
