"""The OpenSees ``genericClient`` element protocol (OpenFresco's element-server protocol).

OpenSees is the TCP client (METHODS.md, last section). Its first message is
11 native int32 — ``[n, n, n, 0, 1, 0, 0, 0, n, 0, dataSize]``: the sizes of
the trial displacement, velocity, acceleration, force and time, then of the
measured displacement, velocity, acceleration, force and time, then
``dataSize = max(user value, 1 + 3n + 1, n²)``. Every later message from the
client is exactly ``dataSize`` native doubles, ``[0]`` the action; the
server answers the get-requests only, each with one vector of ``dataSize``
doubles (forces in the first ``n`` entries, matrices column-major in the
first ``n²``).

Everything read from the wire is bounded here: the handshake is 44 bytes,
``dataSize`` may not exceed :data:`MAX_DATA_SIZE`, and a message is read
as exactly ``dataSize`` doubles into a preallocated buffer.
"""

from __future__ import annotations

import socket
import struct
import sys
from dataclasses import dataclass

import numpy as np

__all__ = ["ACTIONS", "SET_TRIAL", "COMMIT", "GET_FORCE", "GET_INITIAL_STIFF", "GET_TANGENT_STIFF",
           "GET_DAMP", "GET_MASS", "DIE", "GET_REQUESTS", "HANDSHAKE_BYTES", "MAX_DATA_SIZE",
           "MAX_DOFS", "Handshake", "HandshakeError", "ConnectionLost", "parse_handshake",
           "handshake_message", "Channel"]

SET_TRIAL, COMMIT, GET_FORCE, GET_INITIAL_STIFF, GET_TANGENT_STIFF, GET_DAMP, GET_MASS, DIE = (
    3, 5, 10, 12, 13, 14, 15, 99)
#: action code → name (the ones ``genericClient`` sends)
ACTIONS = {SET_TRIAL: "setTrialResponse", COMMIT: "commitState", GET_FORCE: "getForce",
           GET_INITIAL_STIFF: "getInitialStiff", GET_TANGENT_STIFF: "getTangentStiff",
           GET_DAMP: "getDamp", GET_MASS: "getMass", DIE: "DIE"}
#: actions that must be answered
GET_REQUESTS = frozenset((GET_FORCE, GET_INITIAL_STIFF, GET_TANGENT_STIFF, GET_DAMP, GET_MASS))
HANDSHAKE_INTS = 11
HANDSHAKE_BYTES = 4 * HANDSHAKE_INTS
#: largest ``dataSize`` accepted, doubles (512 KiB messages)
MAX_DATA_SIZE = 65536
#: largest element size accepted (interface DOFs)
MAX_DOFS = 64
_NATIVE = "<" if sys.byteorder == "little" else ">"


class HandshakeError(Exception):
    """A first message that does not describe a client of this lab."""


class ConnectionLost(Exception):
    """The peer closed the connection (or it failed) before a whole message arrived."""


@dataclass(frozen=True)
class Handshake:
    """The sizes a ``genericClient`` announces.

    Attributes
    ----------
    n : int
        Interface DOFs (the element's basic DOFs).
    data_size : int
        Doubles per message.
    """

    n: int
    data_size: int


def parse_handshake(raw: bytes, n_expected: int) -> Handshake:
    """Validate the 11 int32 of the first message against the lab's interface.

    Parameters
    ----------
    raw : bytes
        Exactly :data:`HANDSHAKE_BYTES` bytes.
    n_expected : int
        The lab's interface DOFs.

    Returns
    -------
    Handshake

    Raises
    ------
    HandshakeError
        With one line saying what does not fit.
    """
    if len(raw) != HANDSHAKE_BYTES:
        raise HandshakeError(f"handshake of {len(raw)} bytes; expected {HANDSHAKE_BYTES}")
    s = struct.unpack(_NATIVE + "11i", raw)
    n = s[0]
    pattern = (n, n, n, 0, 1, 0, 0, 0, n, 0)
    if tuple(s[:10]) != pattern or not 0 < n <= MAX_DOFS:
        raise HandshakeError(f"handshake sizes {list(s[:10])} are not a genericClient's "
                             f"[n, n, n, 0, 1, 0, 0, 0, n, 0]")
    if n != n_expected:
        raise HandshakeError(f"the element has {n} DOFs; this lab's interface has {n_expected} "
                             f"(one node per interface DOF, -dof 1 each)")
    need = max(1 + 3 * n + 1, n * n)
    if not need <= s[10] <= MAX_DATA_SIZE:
        raise HandshakeError(f"dataSize {s[10]} doubles; expected {need}..{MAX_DATA_SIZE}")
    return Handshake(n=n, data_size=s[10])


def handshake_message(n: int, data_size: int = 256) -> bytes:
    """The first message a ``genericClient`` of ``n`` DOFs sends (for clients and tests).

    Parameters
    ----------
    n : int
        Interface DOFs.
    data_size : int
        Doubles per message (at least ``max(3n + 2, n²)``).
    """
    return struct.pack(_NATIVE + "11i", n, n, n, 0, 1, 0, 0, 0, n, 0,
                       max(int(data_size), 3 * n + 2, n * n))


def _quickack(sock: socket.socket) -> None:
    if _TCP_QUICKACK is not None:
        try:
            sock.setsockopt(socket.IPPROTO_TCP, _TCP_QUICKACK, 1)
        except OSError:
            pass


_TCP_QUICKACK = getattr(socket, "TCP_QUICKACK", None)


class Channel:
    """One client connection: exact-size reads into preallocated buffers, latency-safe.

    ``TCP_NODELAY`` is set, and ``TCP_QUICKACK`` re-armed after every receive
    (Linux): the client leaves Nagle on and sends a setTrialResponse with no
    reply followed at once by a get-request, which would otherwise wait for
    the server's delayed ACK (about 40 ms per exchange).

    Parameters
    ----------
    sock : socket.socket
        A connected socket (its timeout is the idle timeout).
    """

    def __init__(self, sock: socket.socket):
        self.sock = sock
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        _quickack(sock)
        self.data_size = 0
        self.message = np.zeros(0)
        self.reply = np.zeros(0)
        self._view = memoryview(bytearray(0))
        self.bytes_in = 0

    def read_exact(self, view: memoryview) -> None:
        """Fill ``view`` from the socket.

        Parameters
        ----------
        view : memoryview
            Bytes to fill (its length bounds the read).

        Raises
        ------
        ConnectionLost
            On EOF or a socket error.
        socket.timeout
            When nothing arrives within the socket's timeout.
        """
        got, total, sock = 0, len(view), self.sock
        while got < total:
            try:
                k = sock.recv_into(view[got:], total - got)
            except (ConnectionResetError, BrokenPipeError) as exc:
                raise ConnectionLost(str(exc)) from None
            _quickack(sock)
            if k == 0:
                raise ConnectionLost(f"connection closed after {got} of {total} bytes of a message")
            got += k
        self.bytes_in += total

    def read_handshake(self) -> bytes:
        """The first message's 44 bytes."""
        buf = bytearray(HANDSHAKE_BYTES)
        self.read_exact(memoryview(buf))
        return bytes(buf)

    def accept(self, hs: Handshake) -> None:
        """Size the message buffers after an accepted handshake.

        Parameters
        ----------
        hs : Handshake
        """
        self.data_size = hs.data_size
        self.message = np.zeros(hs.data_size)
        self.reply = np.zeros(hs.data_size)
        self._view = memoryview(self.message).cast("B")

    def read_message(self) -> np.ndarray:
        """Read one message of ``dataSize`` doubles; return the buffer (valid until the next)."""
        self.read_exact(self._view)
        return self.message

    def send_reply(self) -> None:
        """Send :attr:`reply` (``dataSize`` doubles)."""
        try:
            self.sock.sendall(memoryview(self.reply).cast("B"))
        except (ConnectionResetError, BrokenPipeError) as exc:
            raise ConnectionLost(str(exc)) from None
