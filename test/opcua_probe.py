"""SCADA on a plant network host: an OPC UA client of the site, run inside a host's
namespace, that subscribes to values and prints each change.

opcua_probe.py URL IDENTITY_DIR NAME PATH...   with the client identity NAME made in
    IDENTITY_DIR (opcua_clients.client_identity), subscribe (publishing interval
    PUBLISHING_MS) to each node of the site's namespace named by PATH once they all exist,
    and print each data change as ``<CLOCK_MONOTONIC s> <path> <value>``; connect again
    after a lost session
"""

from __future__ import annotations

import asyncio
import sys
import time
from pathlib import Path

from asyncua import ua
from opcua_clients import ClientIdentity, connected

from pipe_conveyor_monitor.fieldbus.site_opcua import NAMESPACE_URI

PUBLISHING_MS = 100.0
RETRY_S = 0.5


class Printer:
    """Prints each data change with the path it is of."""

    def __init__(self, paths: dict[str, str]) -> None:
        self.paths = paths

    def datachange_notification(self, node: object, value: object, _data: object) -> None:
        path = self.paths.get(str(node), str(node))
        print(f"{time.monotonic():.3f} {path} {value}", flush=True)


async def watch(url: str, identity: ClientIdentity, paths: list[str]) -> None:
    while True:
        try:
            async with connected(url, identity) as client:
                namespace = ua.Int16(await client.get_namespace_index(NAMESPACE_URI))
                nodes = [client.get_node(ua.NodeId(ua.String(p), namespace)) for p in paths]
                for node in nodes:  # each there (a conveyor not found yet is not): else again
                    await node.read_browse_name()
                printer = Printer({str(n): p for n, p in zip(nodes, paths, strict=True)})
                subscription = await client.create_subscription(PUBLISHING_MS, printer)
                await subscription.subscribe_data_change(nodes)
                while True:
                    await asyncio.sleep(1.0)
                    await client.get_namespace_index(NAMESPACE_URI)  # the session is alive
        except Exception as error:  # as SCADA does: whatever ended the session, again
            print(f"{time.monotonic():.3f} no session: {error!r}", flush=True)
            await asyncio.sleep(RETRY_S)


def main(argv: list[str]) -> None:
    url, directory, name, *paths = argv
    root = Path(directory)
    identity = ClientIdentity(root / f"{name}.der", root / f"{name}.pem", f"urn:scada:{name}")
    asyncio.run(watch(url, identity, paths))


if __name__ == "__main__":
    main(sys.argv[1:])
