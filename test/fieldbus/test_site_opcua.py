"""The site's OPC UA server on loopback, used by a real asyncua client as SCADA would: only
trusted certificates on Basic256Sha256 channels, no anonymous session unless allowed, every
write refused, values that say when they are not known or not current, and data changes
that reach a subscription even when they fall between two reads.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import dataclasses
import socket
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from asyncua import ua
from asyncua.client.client import Client
from asyncua.ua.attribute_ids import AttributeIds
from asyncua.ua.status_codes import StatusCodes
from asyncua.ua.uaerrors import UaStatusCodeError
from cryptography.hazmat.primitives.hashes import SHA256
from loopback import HOST, free_port
from opcua_clients import SIGN, ClientIdentity, client_identity, connected
from waiting import wait_until

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.site_state import ConveyorView, GaugeView, SiteSnapshot
from pipe_conveyor_monitor.fieldbus.opcua_settings import OpcUaSettings, OpcUaSettingsError
from pipe_conveyor_monitor.fieldbus.site_opcua import (
    NAMESPACE_URI,
    SiteOpcUaServer,
    browse_name,
    own_certificate,
)

pytestmark = pytest.mark.unit

LUMP = ConveyorView(
    name="/conveyor_1",
    level=Level.ERROR,
    message="/conveyor_1/supervisor: overload: absolute_limit on gauge_0",
    statuses={},
    open_incidents=1,
    incident_count=3,
    predicted_force_n=45.5,
    heartbeat=12,
    last_heard_s=100.0,
    events=2,
    last_event="opened: absolute_limit on gauge_0",
    gauges={
        "gauge_0": GaugeView(force_n=212.5, level=Level.ERROR),
        "gauge_1": GaugeView(force_n=None, level=Level.OK),
    },
)
QUIET = dataclasses.replace(
    LUMP,
    name="/conveyor_2",
    level=Level.OK,
    message="every status OK",
    open_incidents=None,
    incident_count=None,
    predicted_force_n=None,
    last_event="",
    gauges={},
)
SITE = SiteSnapshot(Level.ERROR, "2 conveyors: 1 OK, 1 ERROR", [LUMP, QUIET])


def serve(state: Path, **settings: Any) -> SiteOpcUaServer:
    server = SiteOpcUaServer(
        OpcUaSettings(address=HOST, port=free_port(), state_directory=str(state), **settings)
    )
    wait_until(lambda: server.status().listening, awaiting="the OPC UA server listening")
    return server


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SiteOpcUaServer]:
    server = serve(tmp_path_factory.mktemp("site") / "opcua")
    server.publish(SITE)
    yield server
    server.close()


@pytest.fixture
def scada(tmp_path: Path, site: SiteOpcUaServer) -> ClientIdentity:
    """A client the site trusts."""
    identity = client_identity(tmp_path, "control_room")
    identity.trust(site.paths.trusted)
    return identity


async def node(client: Client, path: str) -> Any:
    namespace = await client.get_namespace_index(NAMESPACE_URI)
    return client.get_node(ua.NodeId(ua.String(path), ua.Int16(namespace)))


async def read(client: Client, path: str) -> ua.DataValue:
    value = await (await node(client, path)).read_data_value(raise_on_bad_status=False)
    assert isinstance(value, ua.DataValue)
    return value


def refusal(error: pytest.ExceptionInfo[UaStatusCodeError]) -> int:
    return int(error.value.code)


def test_a_trusted_client_reads_every_conveyor_and_gauge_over_both_security_modes(
    site: SiteOpcUaServer, scada: ClientIdentity
) -> None:
    async def session(mode: ua.MessageSecurityMode) -> dict[str, object]:
        async with connected(site.settings.endpoint, scada, mode=mode) as client:
            paths = (
                "Site/Level",
                "Site/ConveyorCount",
                "Site/conveyor_1/Level",
                "Site/conveyor_1/LevelName",
                "Site/conveyor_1/OpenIncidents",
                "Site/conveyor_1/IncidentCount",
                "Site/conveyor_1/PredictedForce",
                "Site/conveyor_1/Heartbeat",
                "Site/conveyor_1/Gauges/gauge_0/Force",
                "Site/conveyor_1/Gauges/gauge_0/Level",
                "Site/conveyor_2/Level",
            )
            return {path: (await read(client, path)).Value.Value for path in paths}  # type: ignore[union-attr]

    for mode in (ua.MessageSecurityMode.SignAndEncrypt, SIGN):
        assert asyncio.run(session(mode)) == {
            "Site/Level": 2,
            "Site/ConveyorCount": 2,
            "Site/conveyor_1/Level": 2,
            "Site/conveyor_1/LevelName": "ERROR",
            "Site/conveyor_1/OpenIncidents": 1,
            "Site/conveyor_1/IncidentCount": 3,
            "Site/conveyor_1/PredictedForce": 45.5,
            "Site/conveyor_1/Heartbeat": 12,
            "Site/conveyor_1/Gauges/gauge_0/Force": 212.5,
            "Site/conveyor_1/Gauges/gauge_0/Level": 2,
            "Site/conveyor_2/Level": 0,
        }


def test_a_value_not_known_has_no_value_and_says_it_is_waiting(
    site: SiteOpcUaServer, scada: ClientIdentity
) -> None:
    async def session() -> list[ua.DataValue]:
        async with connected(site.settings.endpoint, scada) as client:
            return [
                await read(client, "Site/conveyor_2/PredictedForce"),
                await read(client, "Site/conveyor_1/Gauges/gauge_1/Force"),
            ]

    for value in asyncio.run(session()):
        assert value.StatusCode is not None
        assert value.StatusCode.value == StatusCodes.BadWaitingForInitialData
        assert value.Value is None or value.Value.Value is None


def test_a_client_without_a_trusted_certificate_is_refused_kept_and_trusted_without_a_restart(
    tmp_path: Path,
) -> None:
    server = serve(tmp_path / "opcua")
    stranger = client_identity(tmp_path / "clients", "stranger")

    async def session() -> int:
        async with connected(server.settings.endpoint, stranger) as client:
            return int((await read(client, "Site/ConveyorCount")).Value.Value or 0)  # type: ignore[union-attr]

    try:
        server.publish(SiteSnapshot(Level.OK, "1 conveyor", [QUIET]))
        with pytest.raises(UaStatusCodeError) as refused:
            asyncio.run(session())
        assert refusal(refused) == StatusCodes.BadCertificateUntrusted
        (kept,) = (tmp_path / "opcua" / "rejected").iterdir()
        assert kept.read_bytes() == stranger.certificate.read_bytes()
        assert server.status().refused_clients == 1
        serving, refused_notice = server.take_notices()
        assert serving == f"OPC UA: serving {server.settings.endpoint}"
        assert "not trusted" in refused_notice
        assert str(server.paths.trusted) in refused_notice
        # an operator moves it into the trust list: the next session is let in
        kept.rename(server.paths.trusted / kept.name)
        assert asyncio.run(session()) == 1
    finally:
        server.close()


def test_a_session_without_a_user_certificate_is_refused_unless_anonymous_is_allowed(
    tmp_path: Path, site: SiteOpcUaServer, scada: ClientIdentity
) -> None:
    async def anonymous(server: SiteOpcUaServer) -> object:
        async with connected(server.settings.endpoint, scada, as_user=False) as client:
            return (await read(client, "Site/Level")).Value.Value  # type: ignore[union-attr]

    with pytest.raises(UaStatusCodeError) as refused:
        asyncio.run(anonymous(site))
    assert refusal(refused) == StatusCodes.BadIdentityTokenRejected
    allowing = serve(tmp_path / "anonymous", allow_anonymous=True)
    try:
        scada.trust(allowing.paths.trusted)
        allowing.publish(SITE)
        wait_until(lambda: asyncio.run(anonymous(allowing)) == 2, awaiting="an anonymous read")
    finally:
        allowing.close()


def test_there_is_no_endpoint_without_security(site: SiteOpcUaServer) -> None:
    async def endpoints() -> set[tuple[str, ua.MessageSecurityMode]]:
        client = Client(site.settings.endpoint, timeout=5.0)
        return {
            (e.SecurityPolicyUri.rsplit("#", 1)[-1], e.SecurityMode)
            for e in await client.connect_and_get_server_endpoints()
        }

    assert asyncio.run(endpoints()) == {
        ("Basic256Sha256", ua.MessageSecurityMode.Sign),
        ("Basic256Sha256", ua.MessageSecurityMode.SignAndEncrypt),
    }


def test_every_write_and_every_change_to_the_address_space_is_refused(
    site: SiteOpcUaServer, scada: ClientIdentity
) -> None:
    refused_before = site.status().refused_requests

    async def attempts() -> list[int]:
        codes = []
        async with connected(site.settings.endpoint, scada) as client:
            level = await node(client, "Site/conveyor_1/Level")
            for attempt in (
                level.write_value(ua.DataValue(ua.Variant(0, ua.VariantType.UInt16))),
                level.write_attribute(
                    AttributeIds.DisplayName, ua.DataValue(ua.Variant(ua.LocalizedText("OK")))
                ),
                client.nodes.objects.add_object(ua.NodeId(ua.String("X"), ua.Int16(1)), "X"),
                level.delete(),
                client.nodes.server.call_method("0:GetMonitoredItems", ua.Variant(1)),
            ):
                with pytest.raises(UaStatusCodeError) as refused:
                    await attempt
                codes.append(refusal(refused))
            codes.append(int((await read(client, "Site/conveyor_1/Level")).Value.Value))  # type: ignore[union-attr]
        return codes

    *refusals, level_after = asyncio.run(attempts())
    assert refusals == [StatusCodes.BadUserAccessDenied] * 5
    assert level_after == 2
    assert site.status().refused_requests - refused_before == 5


def test_a_short_error_reaches_a_subscribed_client_even_between_two_of_its_reads(
    tmp_path: Path, scada: ClientIdentity
) -> None:
    server = serve(tmp_path / "opcua")
    scada.trust(server.paths.trusted)
    server.publish(SiteSnapshot(Level.OK, "1 conveyor", [QUIET]))
    changes: list[int] = []

    class Handler:
        def datachange_notification(self, _node: object, value: int, _data: object) -> None:
            changes.append(value)

    async def session() -> tuple[list[int], int]:
        async with connected(server.settings.endpoint, scada) as client:
            subscription = await client.create_subscription(300.0, Handler())
            await subscription.subscribe_data_change(await node(client, "Site/conveyor_2/Level"))
            while changes != [0]:
                await asyncio.sleep(0.01)
            # an ERROR that lasts less than one publishing interval and one read
            server.publish(
                SiteSnapshot(Level.ERROR, "", [dataclasses.replace(QUIET, level=Level.ERROR)])
            )
            server.publish(SiteSnapshot(Level.OK, "", [QUIET]))
            read_after = int((await read(client, "Site/conveyor_2/Level")).Value.Value)  # type: ignore[union-attr]
            while len(changes) < 3:
                await asyncio.sleep(0.01)
            return changes, read_after

    try:
        seen, read_after = asyncio.run(asyncio.wait_for(session(), 20.0))
    finally:
        server.close()
    assert read_after == 0  # a client that only reads missed it
    assert seen == [0, 2, 0]


def test_a_silent_conveyors_values_are_its_last_usable_ones(
    site: SiteOpcUaServer, scada: ClientIdentity
) -> None:
    silent = dataclasses.replace(LUMP, message="silent for 4.0 s; last heard in ERROR: lump")
    site.publish(SiteSnapshot(Level.ERROR, "", [silent, QUIET]))

    async def session() -> tuple[ua.DataValue, ua.DataValue]:
        async with connected(site.settings.endpoint, scada) as client:
            return (
                await read(client, "Site/conveyor_1/Gauges/gauge_0/Force"),
                await read(client, "Site/conveyor_1/Level"),
            )

    try:
        force, level = asyncio.run(session())
    finally:
        site.publish(SITE)
    assert force.Value is not None
    assert force.Value.Value == 212.5
    assert force.StatusCode is not None
    assert force.StatusCode.value == StatusCodes.UncertainLastUsableValue
    assert level.StatusCode is not None
    assert level.StatusCode.value == StatusCodes.Good  # its level is what is known now


def test_the_server_makes_its_certificate_once_even_with_two_starting_and_keeps_its_key_private(
    tmp_path: Path,
) -> None:
    paths = OpcUaSettings(state_directory=str(tmp_path)).paths()
    with concurrent.futures.ThreadPoolExecutor(4) as starting:
        made = list(starting.map(lambda _: own_certificate(paths, "urn:site"), range(4)))
    assert len({certificate.fingerprint(SHA256()) for certificate, _ in made}) == 1
    assert len({key for _, key in made}) == 1
    assert stat.S_IMODE(paths.private_key.stat().st_mode) == 0o600
    assert sorted(p.name for p in paths.certificate.parent.iterdir()) == [
        "certificate.der",
        "private_key.pem",
    ]
    again, _ = own_certificate(paths, "urn:site")
    assert again == made[0][0]


def test_a_given_certificate_that_is_not_one_is_refused_by_name(tmp_path: Path) -> None:
    (tmp_path / "server.der").write_bytes(b"not a certificate")
    (tmp_path / "server.pem").write_bytes(b"not a key")
    settings = OpcUaSettings(
        certificate=str(tmp_path / "server.der"), private_key=str(tmp_path / "server.pem")
    )
    with pytest.raises(OpcUaSettingsError, match=r"certificate = '.*server\.der'"):
        own_certificate(settings.paths(), "urn:site")


def test_an_endpoint_in_use_is_an_error_with_the_reason_until_it_is_free(tmp_path: Path) -> None:
    with socket.create_server((HOST, 0)) as busy:
        port = busy.getsockname()[1]
        server = SiteOpcUaServer(
            OpcUaSettings(address=HOST, port=port, state_directory=str(tmp_path), retry_s=0.1)
        )
        try:
            wait_until(lambda: server.status().failure is not None, awaiting="a failure")
            report = server.report()
            assert report.level is Level.ERROR
            assert "Address already in use" in report.message
        except BaseException:
            server.close()
            raise
    try:
        wait_until(lambda: server.status().listening, awaiting="listening once the port is free")
    finally:
        server.close()


def test_settings_it_cannot_run_with_are_refused_by_name() -> None:
    with pytest.raises(OpcUaSettingsError, match="not an IP address"):
        OpcUaSettings(address="scada.local")
    with pytest.raises(OpcUaSettingsError, match="go together"):
        OpcUaSettings(certificate="server.der")


def test_a_conveyors_node_name_is_its_namespace_without_the_leading_slash() -> None:
    assert browse_name("/conveyor_1") == "conveyor_1"
    assert browse_name("/plant/north/conveyor_1") == "plant.north.conveyor_1"
