"""The site served to SCADA over OPC UA (asyncua), read-only and secured.

Address space (namespace ``urn:pipe_conveyor_monitor:site``, string node ids equal to the
browse path, so that a client can address a value directly)::

    Objects/Site/{Level, LevelName, Health, ConveyorCount}
    Objects/Site/<conveyor>/{Level, LevelName, Health, OpenIncidents, IncidentCount,
                             PredictedForce, Heartbeat, Events, LastEvent}
    Objects/Site/<conveyor>/Gauges/<gauge>/{Force, Level, LevelName}

``<conveyor>`` is the conveyor's namespace without its leading slash (``conveyor_1``; a
nested one's slashes become dots). Levels are DiagnosticStatus's numbers (0 OK, 1 WARN,
2 ERROR, 3 STALE) as UInt16, forces in N as Double. A value not known yet has no value and
the status ``BadWaitingForInitialData``; a conveyor's values while it is silent keep their
last value with ``UncertainLastUsableValue``: nothing made up is ever shown as good. Each
change is written as it happens, so a client's data-change subscription gets a short ERROR
even when it falls between two of its reads.

Security: only ``Basic256Sha256`` endpoints, Sign and SignAndEncrypt (no unsecured one),
with the server's own certificate (made on first start, :mod:`opcua_settings`) or a given
one. A client's certificate must be in the trust list (``trusted/``, read again at every new
session, so trusting a client needs no restart); a refused one is copied to ``rejected/``.
The user identity is the client's certificate; anonymous sessions only where
``allow_anonymous``. Every request that would change anything (Write, HistoryUpdate, Call,
AddNodes, DeleteNodes, references, RegisterServer) is refused with ``BadUserAccessDenied``
and counted, and no variable is writable.

The server runs an asyncio loop on a thread of its own; :meth:`SiteOpcUaServer.publish` is
called from any thread and applies each snapshot in order.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import datetime
import hashlib
import logging
import os
import socket
import tempfile
import threading
from pathlib import Path
from typing import Any

from asyncua import ua
from asyncua.common.utils import ServiceError
from asyncua.crypto import cert_gen
from asyncua.crypto.permission_rules import PermissionRuleset, User, UserRole
from asyncua.crypto.truststore import TrustStore
from asyncua.crypto.validator import CertificateValidator, CertificateValidatorOptions
from asyncua.server.server import Server
from asyncua.server.user_managers import UserManager
from asyncua.ua.object_ids import ObjectIds
from asyncua.ua.status_codes import StatusCodes
from cryptography import x509
from cryptography.hazmat.primitives.asymmetric import rsa
from cryptography.hazmat.primitives.serialization import Encoding, load_pem_private_key
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.detection.site_state import SiteSnapshot
from pipe_conveyor_monitor.fieldbus.opcua_settings import (
    OpcUaPaths,
    OpcUaSettings,
    OpcUaSettingsError,
)

__all__ = [
    "NAMESPACE_URI",
    "OpcUaServerStatus",
    "Reading",
    "SiteOpcUaServer",
    "browse_name",
    "own_certificate",
    "readings",
]

NAMESPACE_URI = "urn:pipe_conveyor_monitor:site"
STOP_TIMEOUT_S = 10.0
CERTIFICATE_DAYS = 3650
EXPIRY_WARNING = datetime.timedelta(days=30)
KEY_MODE = 0o600

READ_REQUESTS = frozenset(
    ua.NodeId(ua.Int32(type_id))
    for type_id in (
        ObjectIds.ReadRequest_Encoding_DefaultBinary,
        ObjectIds.BrowseRequest_Encoding_DefaultBinary,
        ObjectIds.BrowseNextRequest_Encoding_DefaultBinary,
        ObjectIds.TranslateBrowsePathsToNodeIdsRequest_Encoding_DefaultBinary,
        ObjectIds.RegisterNodesRequest_Encoding_DefaultBinary,
        ObjectIds.UnregisterNodesRequest_Encoding_DefaultBinary,
        ObjectIds.HistoryReadRequest_Encoding_DefaultBinary,
        ObjectIds.CreateSubscriptionRequest_Encoding_DefaultBinary,
        ObjectIds.ModifySubscriptionRequest_Encoding_DefaultBinary,
        ObjectIds.DeleteSubscriptionsRequest_Encoding_DefaultBinary,
        ObjectIds.TransferSubscriptionsRequest_Encoding_DefaultBinary,
        ObjectIds.CreateMonitoredItemsRequest_Encoding_DefaultBinary,
        ObjectIds.ModifyMonitoredItemsRequest_Encoding_DefaultBinary,
        ObjectIds.DeleteMonitoredItemsRequest_Encoding_DefaultBinary,
        ObjectIds.SetMonitoringModeRequest_Encoding_DefaultBinary,
        ObjectIds.SetPublishingModeRequest_Encoding_DefaultBinary,
        ObjectIds.PublishRequest_Encoding_DefaultBinary,
        ObjectIds.RepublishRequest_Encoding_DefaultBinary,
        ObjectIds.CloseSecureChannelRequest_Encoding_DefaultBinary,
    )
)
"""Every request a session may make: reading, browsing and subscribing (session requests
themselves are checked before any user exists)."""

WAITING = ua.StatusCode(ua.UInt32(StatusCodes.BadWaitingForInitialData))
LAST_USABLE = ua.StatusCode(ua.UInt32(StatusCodes.UncertainLastUsableValue))
GOOD = ua.StatusCode(ua.UInt32(StatusCodes.Good))

MAX_CONNECTIONS = 64
PENDING_ACTIVATION_S = 10.0
"""A connection that has not activated a session within this is closed."""

UINT16, UINT32 = ua.VariantType.UInt16, ua.VariantType.UInt32
DOUBLE, STRING = ua.VariantType.Double, ua.VariantType.String
INITIAL: dict[ua.VariantType, Value] = {UINT16: 0, UINT32: 0, DOUBLE: 0.0, STRING: ""}
"""A new variable's value for the moment before its first write (never read as data)."""

Value = int | float | str | None
"""A variable's value; None: not known."""


@dataclasses.dataclass(frozen=True)
class Reading:
    """One variable's value now (None: not known), its type, and whether it is current
    (False: the last usable value of a silent conveyor).
    """

    value: Value
    variant: ua.VariantType
    current: bool = True

    def data_value(self, now: ua.DateTime) -> ua.DataValue:
        """As OPC UA shows it: no value and BadWaitingForInitialData when not known, the
        value with UncertainLastUsableValue when not current, else Good.
        """
        status = WAITING if self.value is None else GOOD if self.current else LAST_USABLE
        return ua.DataValue(
            ua.Variant() if self.value is None else ua.Variant(self.value, self.variant),
            StatusCode=status,
            SourceTimestamp=now,
            ServerTimestamp=now,
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class OpcUaServerStatus:
    """Listening or not (and why not), clients connected now, requests and clients refused,
    and the server certificate's expiry.
    """

    listening: bool
    failure: str | None
    connections: int
    refused_requests: int
    refused_clients: int
    certificate_expires: datetime.datetime


def browse_name(conveyor: str) -> str:
    """A conveyor's node name: its namespace without the leading slash, slashes as dots."""
    return conveyor.strip("/").replace("/", ".")


def _x509_of(data: bytes) -> x509.Certificate:
    return (
        x509.load_pem_x509_certificate(data)
        if b"-----BEGIN" in data
        else (x509.load_der_x509_certificate(data))
    )


def own_certificate(paths: OpcUaPaths, application_uri: str) -> tuple[x509.Certificate, bytes]:
    """The server's certificate and its private key (PEM): read from ``paths``, or, for the
    server's own, made there if missing (a 2048-bit RSA key, readable by its owner only, and
    a self-signed certificate for ``CERTIFICATE_DAYS`` with the application URI and this
    host's name). Another instance that makes them at the same moment wins; both use its.

    Raises:
        OpcUaSettingsError: a given file is missing or not a certificate or key (which one).
    """
    if paths.created:
        paths.certificate.parent.mkdir(parents=True, exist_ok=True)
        if not paths.private_key.exists():
            key = cert_gen.generate_private_key()
            _write_new(paths.private_key, cert_gen.dump_private_key_as_pem(key), KEY_MODE)
        if not paths.certificate.exists():
            certificate = cert_gen.generate_self_signed_app_certificate(
                _read_key(paths.private_key),
                application_uri,
                {"commonName": f"pipe_conveyor_monitor site@{socket.gethostname()}"},
                [
                    x509.UniformResourceIdentifier(application_uri),
                    x509.DNSName(socket.gethostname()),
                ],
                extended=[ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH],
                days=CERTIFICATE_DAYS,
            )
            _write_new(paths.certificate, certificate.public_bytes(Encoding.DER), 0o644)
    try:
        certificate = _x509_of(paths.certificate.read_bytes())
    except (OSError, ValueError) as error:
        raise OpcUaSettingsError(f"certificate = {str(paths.certificate)!r}: {error}") from None
    _read_key(paths.private_key)
    return certificate, paths.private_key.read_bytes()


def _read_key(path: Path) -> rsa.RSAPrivateKey:
    try:
        key = load_pem_private_key(path.read_bytes(), password=None)
    except (OSError, ValueError, TypeError) as error:
        raise OpcUaSettingsError(f"private_key = {str(path)!r}: {error}") from None
    if not isinstance(key, rsa.RSAPrivateKey):
        raise OpcUaSettingsError(
            f"private_key = {str(path)!r}: not an RSA key (Basic256Sha256 needs one)"
        )
    return key


def _write_new(path: Path, data: bytes, mode: int) -> None:
    """Write ``path`` whole or not at all; if another process wrote it first, keep theirs."""
    descriptor, name = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    temporary = Path(name)
    os.fchmod(descriptor, mode)
    with os.fdopen(descriptor, "wb") as file:
        file.write(data)
        file.flush()
        os.fsync(file.fileno())
    try:
        os.link(temporary, path)  # fails if it exists: the first one made stays
    except FileExistsError:
        pass
    finally:
        temporary.unlink()


def _node_id(path: str, namespace: int) -> ua.NodeId:
    return ua.NodeId(ua.String(path), ua.Int16(namespace))


class _ReadOnlyRules(PermissionRuleset):
    """Lets a session read, browse and subscribe, and nothing else; counts what it refuses."""

    def __init__(self, owner: SiteOpcUaServer) -> None:
        self._owner = owner

    def check_validity(self, user: User, action_type_id: ua.NodeId, body: object) -> bool:
        if action_type_id in READ_REQUESTS:
            return True
        self._owner.count_refused_request()
        return False


class _CertificateUsers(UserManager):
    """Every session's user is an ordinary one (never asyncua's admin): who it is was settled
    by its certificate and token type.
    """

    def get_user(
        self,
        iserver: object,
        username: str | None = None,
        password: str | None = None,
        certificate: object = None,
    ) -> User | None:
        return User(role=UserRole.User if certificate is not None else UserRole.Anonymous)


class _TrustList:
    """The client certificate check: valid, meant for a client, its URI its application's,
    and in ``trusted/`` (read again for each session); a refused one is kept in
    ``rejected/``.
    """

    def __init__(self, owner: SiteOpcUaServer, paths: OpcUaPaths) -> None:
        self._owner = owner
        self._paths = paths
        self._store = TrustStore([paths.trusted], [])
        self._validator = CertificateValidator(
            CertificateValidatorOptions.TRUSTED_VALIDATION
            | CertificateValidatorOptions.PEER_CLIENT,
            self._store,
        )

    async def __call__(
        self, certificate: x509.Certificate, application: ua.ApplicationDescription
    ) -> None:
        try:
            self._paths.trusted.mkdir(parents=True, exist_ok=True)
            await self._store.load()
        except (OSError, ValueError):  # nothing trusted (an empty store) or unreadable
            self._owner.count_refused_client(certificate, self._reject(certificate))
            raise ServiceError(ua.UInt32(StatusCodes.BadCertificateUntrusted)) from None
        try:
            await self._validator.validate(certificate, application)
        except ServiceError:
            self._owner.count_refused_client(certificate, self._reject(certificate))
            raise

    def _reject(self, certificate: x509.Certificate) -> Path | None:
        data = certificate.public_bytes(Encoding.DER)
        path = self._paths.rejected / f"{hashlib.sha1(data, usedforsecurity=False).hexdigest()}.der"
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        except OSError:
            return None
        return path


def _common_name(certificate: x509.Certificate) -> str:
    names = certificate.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return str(names[0].value) if names else certificate.subject.rfc4514_string()


def readings(snapshot: SiteSnapshot) -> dict[str, Reading]:
    """Every variable of the address space by its path (= its string node id)."""
    found: dict[str, Reading] = {
        "Site/Level": Reading(int(snapshot.level), UINT16),
        "Site/LevelName": Reading(snapshot.level.name, STRING),
        "Site/Health": Reading(snapshot.message, STRING),
        "Site/ConveyorCount": Reading(len(snapshot.conveyors), UINT32),
    }
    for view in snapshot.conveyors:
        base = f"Site/{browse_name(view.name)}"
        heard = view.level is not Level.STALE and not view.message.startswith("silent")
        found |= {
            f"{base}/Level": Reading(int(view.level), UINT16),
            f"{base}/LevelName": Reading(view.level.name, STRING),
            f"{base}/Health": Reading(view.message, STRING),
            f"{base}/OpenIncidents": Reading(view.open_incidents, UINT32, heard),
            f"{base}/IncidentCount": Reading(view.incident_count, UINT32, heard),
            f"{base}/PredictedForce": Reading(view.predicted_force_n, DOUBLE, heard),
            f"{base}/Heartbeat": Reading(view.heartbeat, UINT32, heard),
            f"{base}/Events": Reading(view.events, UINT32, heard),
            f"{base}/LastEvent": Reading(view.last_event or None, STRING, heard),
        }
        for gauge, gauge_view in view.gauges.items():
            path = f"{base}/Gauges/{gauge}"
            found |= {
                f"{path}/Force": Reading(gauge_view.force_n, DOUBLE, heard),
                f"{path}/Level": Reading(int(gauge_view.level), UINT16),
                f"{path}/LevelName": Reading(gauge_view.level.name, STRING),
            }
    return found


class SiteOpcUaServer:
    """Serves the latest :class:`SiteSnapshot` until :meth:`close`."""

    def __init__(self, settings: OpcUaSettings) -> None:
        self.settings = settings
        self.paths = settings.paths()
        # asyncua logs each refused client and request with a traceback; what matters is in
        # the status (and so in diagnostics) and in the notices
        logging.getLogger("asyncua").setLevel(logging.CRITICAL)
        self._certificate, self._key = own_certificate(self.paths, settings.application_uri)
        self._lock = threading.Lock()
        self._listening = False
        self._failure: str | None = None
        self._refused_requests = self._refused_clients = 0
        self._notices: list[str] = []
        self._server: Server | None = None
        self._namespace = 0
        self._nodes: dict[str, Any] = {}
        self._written: dict[str, tuple[Value, bool]] = {}
        self._snapshot: SiteSnapshot | None = None
        self._shown = asyncio.Lock()
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(
            target=self._loop.run_forever, name="site-opcua", daemon=True
        )
        self._thread.start()
        self._task = asyncio.run_coroutine_threadsafe(self._serve(), self._loop)

    def publish(self, snapshot: SiteSnapshot) -> None:
        """Show ``snapshot`` (applied on the server's loop, after every earlier one)."""
        self._loop.call_soon_threadsafe(self._take, snapshot)

    def status(self) -> OpcUaServerStatus:
        """Listening or the reason not, the counts, the certificate's expiry."""
        server = self._server
        connections = len(server.bserver.clients) if server and server.bserver else 0
        with self._lock:
            return OpcUaServerStatus(
                listening=self._listening,
                failure=self._failure,
                connections=connections,
                refused_requests=self._refused_requests,
                refused_clients=self._refused_clients,
                certificate_expires=self._certificate.not_valid_after_utc,
            )

    def report(self) -> HealthReport:
        """ERROR while not listening; WARN when the server certificate expires within 30
        days (or has); else OK. Values: the endpoint, the counts, the files, the expiry.
        """
        status = self.status()
        values = {
            "endpoint": self.settings.endpoint,
            "connections": str(status.connections),
            "refused_requests": str(status.refused_requests),
            "refused_clients": str(status.refused_clients),
            "certificate": str(self.paths.certificate),
            "trusted": str(self.paths.trusted),
            "allow_anonymous": str(self.settings.allow_anonymous).lower(),
            "certificate_expires": status.certificate_expires.isoformat(),
        }
        if not status.listening:
            message = (
                f"{status.failure or 'starting'}; trying again every {self.settings.retry_s:g} s"
            )
            return HealthReport(level=Level.ERROR, message=message, values=values)
        serving = (
            f"serving {self.settings.endpoint}: {status.connections} connections, "
            f"{status.refused_requests} requests refused (not reads), "
            f"{status.refused_clients} clients refused"
        )
        if status.certificate_expires - datetime.datetime.now(datetime.UTC) < EXPIRY_WARNING:
            expiry = f"the server certificate expires {values['certificate_expires']}"
            return HealthReport(level=Level.WARN, message=f"{serving}; {expiry}", values=values)
        return HealthReport(level=Level.OK, message=serving, values=values)

    def take_notices(self) -> list[str]:
        """The lines for the log since the previous call (listening, clients refused)."""
        with self._lock:
            notices, self._notices = self._notices, []
        return notices

    def close(self) -> None:
        """Stop serving (every connection closed), end the thread."""
        if not self._thread.is_alive():
            return
        with contextlib.suppress(TimeoutError, asyncio.CancelledError):
            asyncio.run_coroutine_threadsafe(self._finish(), self._loop).result(STOP_TIMEOUT_S)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(STOP_TIMEOUT_S)
        if not self._thread.is_alive():
            self._loop.close()

    # --- called on the server's loop ------------------------------------------------------

    def count_refused_request(self) -> None:
        with self._lock:
            self._refused_requests += 1

    def count_refused_client(self, certificate: x509.Certificate, kept: Path | None) -> None:
        where = f"kept as {kept}" if kept else "not kept: rejected/ cannot be written"
        with self._lock:
            self._refused_clients += 1
            self._notices.append(
                f"OPC UA: refused client {_common_name(certificate)!r}: its certificate is "
                f"not trusted ({where}; copy it to {self.paths.trusted} to trust it)"
            )

    def _take(self, snapshot: SiteSnapshot) -> None:
        self._snapshot = snapshot
        if self._server is not None:
            self._loop.create_task(self._show(snapshot))

    async def _finish(self) -> None:
        self._task.cancel()
        server, self._server = self._server, None
        if server is not None:
            await server.stop()
        self._set_listening(False, "stopped")

    async def _serve(self) -> None:
        while True:
            server = await self._new_server()
            try:
                await server.start()
            except OSError as error:
                reason = os.strerror(error.errno) if error.errno else str(error)
                self._set_listening(False, f"cannot listen on {self.settings.endpoint}: {reason}")
                await asyncio.sleep(self.settings.retry_s)
                continue
            self._server = server
            self._set_listening(True, None)
            if self._snapshot is not None:
                await self._show(self._snapshot)
            await asyncio.Event().wait()  # serving until close() cancels this task

    async def _new_server(self) -> Server:
        server = Server(user_manager=_CertificateUsers())
        await server.init()
        server.iserver.max_connections = MAX_CONNECTIONS
        server.iserver.max_pending_activation_seconds = PENDING_ACTIVATION_S
        server.set_endpoint(self.settings.endpoint)
        server.set_server_name("pipe_conveyor_monitor site")
        await server.set_application_uri(self.settings.application_uri)
        server.allow_remote_admin(False)
        await server.load_certificate(self._certificate.public_bytes(Encoding.DER))
        await server.load_private_key(self._key, format="pem")
        server.set_security_policy(
            [
                ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt,
                ua.SecurityPolicyType.Basic256Sha256_Sign,
            ],
            permission_ruleset=_ReadOnlyRules(self),  # type: ignore[arg-type]
        )
        tokens: list[type] = [ua.X509IdentityToken]
        if self.settings.allow_anonymous:
            tokens.append(ua.AnonymousIdentityToken)
        server.set_identity_tokens(tokens)
        server.set_certificate_validator(_TrustList(self, self.paths))
        self._namespace = await server.register_namespace(NAMESPACE_URI)
        self._nodes = {"": server.nodes.objects}
        self._written = {}
        return server

    async def _show(self, snapshot: SiteSnapshot) -> None:
        """Write each variable whose value or currency changed (creating new ones)."""
        async with self._shown:  # one snapshot after the other, in order
            server = self._server
            if server is None:
                return
            now = ua.DateTime.now(datetime.UTC)
            for path, reading in readings(snapshot).items():
                shown = (reading.value, reading.current)
                if self._written.get(path) == shown:
                    continue
                node = self._nodes.get(path) or await self._variable(path, reading.variant)
                await server.write_attribute_value(node.nodeid, reading.data_value(now))
                self._written[path] = shown

    async def _variable(self, path: str, variant: ua.VariantType) -> Any:  # noqa: ANN401 (asyncua's Node)
        parent, _, name = path.rpartition("/")
        owner = await self._object(parent)
        node = await owner.add_variable(
            _node_id(path, self._namespace),
            ua.QualifiedName(name, self._namespace),
            ua.Variant(INITIAL[variant], variant),
            variant,
        )
        self._nodes[path] = node
        return node

    async def _object(self, path: str) -> Any:  # noqa: ANN401 (asyncua's Node)
        if path in self._nodes:
            return self._nodes[path]
        parent, _, name = path.rpartition("/")
        owner = await self._object(parent)
        node = await owner.add_object(
            _node_id(path, self._namespace), ua.QualifiedName(name, self._namespace)
        )
        self._nodes[path] = node
        return node

    def _set_listening(self, listening: bool, failure: str | None) -> None:
        with self._lock:
            if listening and not self._listening:
                self._notices.append(f"OPC UA: serving {self.settings.endpoint}")
            elif failure and failure not in {self._failure, "stopped"}:
                self._notices.append(f"OPC UA: {failure}")
            self._listening, self._failure = listening, failure
