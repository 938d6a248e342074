"""The genericClient framing: handshakes validated, sizes bounded."""

import struct

import pytest
from hypothesis import given, settings, strategies as st

from vlab.serve.protocol import (HANDSHAKE_BYTES, MAX_DATA_SIZE, HandshakeError, handshake_message,
                                 parse_handshake)


def test_a_genericclient_handshake_is_accepted():
    hs = parse_handshake(handshake_message(3, 256), 3)
    assert (hs.n, hs.data_size) == (3, 256)
    # dataSize grows to n² for a large element (OpenSees: max(user, 3n + 2, n²))
    assert parse_handshake(handshake_message(20, 256), 20).data_size == 400


@pytest.mark.parametrize("ints, match", [
    ((2, 2, 2, 0, 1, 0, 0, 0, 2, 0, 256), "2 DOFs; this lab's interface has 1"),
    ((1, 1, 1, 0, 1, 0, 0, 0, 1, 0, 4), "dataSize 4"),
    ((1, 1, 1, 0, 1, 0, 0, 0, 1, 0, MAX_DATA_SIZE + 1), "dataSize"),
    ((1, 1, 1, 1, 1, 0, 0, 0, 1, 0, 256), "not a genericClient"),
    ((-1, -1, -1, 0, 1, 0, 0, 0, -1, 0, 256), "not a genericClient"),
])
def test_handshakes_that_do_not_fit_are_refused(ints, match):
    with pytest.raises(HandshakeError, match=match):
        parse_handshake(struct.pack("<11i", *ints), 1)


@settings(deadline=None)       # no wall-clock bound per example (a loaded runner); CI: derandomised
@given(st.binary(min_size=HANDSHAKE_BYTES, max_size=HANDSHAKE_BYTES), st.integers(1, 4))
def test_any_44_bytes_are_accepted_or_refused_with_a_reason(raw, n):
    try:
        hs = parse_handshake(raw, n)
    except HandshakeError as exc:
        assert str(exc)
    else:
        assert hs.n == n and hs.data_size <= MAX_DATA_SIZE
