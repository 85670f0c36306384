"""Modbus TCP frames by hand, as an odd or hostile client (or one with too many sockets for
pymodbus's select()) sends them.
"""

from __future__ import annotations

import socket
import struct


def request(unit: int, pdu: bytes, transaction: int = 7) -> bytes:
    """A Modbus TCP frame: MBAP header (transaction, protocol 0, length, unit) and the PDU."""
    return struct.pack(">HHHB", transaction, 0, len(pdu) + 1, unit) + pdu


def answer(connection: socket.socket) -> bytes:
    """One whole reply frame from the server."""
    head = connection.recv(7, socket.MSG_WAITALL)
    (length,) = struct.unpack_from(">H", head, 4)
    return head + connection.recv(length - 1, socket.MSG_WAITALL)
