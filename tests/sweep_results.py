"""Reading a sweep's results.csv in tests: whole rows, and the values a rerun must repeat."""

import csv

from vlab.sweep import TIMING_COLUMNS


def table(path):
    """results.csv as (header, rows); every row must be whole."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    assert all(len(r) == len(head) for r in body), "a half row in results.csv"
    return head, body


def values(path, n_keys: int = 1):
    """{case: {column: text}} without the timing columns; a case is its first ``n_keys`` columns."""
    head, body = table(path)
    keep = [i for i, h in enumerate(head) if h not in TIMING_COLUMNS]
    out = {}
    for r in body:
        case = tuple(r[:n_keys])
        assert case not in out, f"case {case} twice in results.csv"
        out[case] = {head[i]: r[i] for i in keep}
    return out
