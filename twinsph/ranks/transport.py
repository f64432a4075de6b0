"""Rows of NumPy arrays sent between ranks: one MPI Alltoallv for all of them.

Every rank calls `send_rows` with the same list of array kinds; each sends, to every rank s,
the rows `rows_to[s]` of each array, and receives the rows the others send it, in rank
order (rank 0's first), each rank's in the order it listed them.
"""

from __future__ import annotations

import numpy as np


def exchange_counts(comm, counts: np.ndarray) -> np.ndarray:
    """(R,) how many rows each rank sends here, from `counts` (R,) how many go to each."""
    received = np.empty(comm.size, np.int64)
    comm.Alltoall(np.ascontiguousarray(counts, np.int64), received)
    return received


def send_rows(comm, arrays: list[np.ndarray], rows_to: list[np.ndarray],
              received_counts: np.ndarray | None = None) -> list[np.ndarray]:
    """For each array (N, ...) here, the rows received from every rank, stacked (M, ...).

    rows_to: R index arrays, the rows of this rank's arrays that go to each rank (its own
    entry is ignored: a rank sends nothing to itself). received_counts: the (R,) counts of
    `exchange_counts` when the caller has them (a halo refresh), else exchanged here. The
    rows of all the arrays travel packed side by side as bytes, in one Alltoallv.
    """
    rows_to = [np.empty(0, np.int64) if s == comm.rank else np.asarray(rows, np.int64)
               for s, rows in enumerate(rows_to)]
    counts = np.array([len(rows) for rows in rows_to], np.int64)
    if received_counts is None:
        received_counts = exchange_counts(comm, counts)
    order = np.concatenate(rows_to) if rows_to else np.empty(0, np.int64)
    widths = [array.dtype.itemsize * int(np.prod(array.shape[1:], dtype=np.int64))
              for array in arrays]
    row_bytes = sum(widths)
    outgoing = np.empty((len(order), row_bytes), np.uint8)
    start = 0
    for array, width in zip(arrays, widths, strict=True):
        rows = np.ascontiguousarray(array[order])
        outgoing[:, start:start + width] = rows.view(np.uint8).reshape(len(order), width)
        start += width
    total = int(received_counts.sum())
    incoming = np.empty((total, row_bytes), np.uint8)
    comm.Alltoallv([outgoing, counts * row_bytes], [incoming, received_counts * row_bytes])
    received, start = [], 0
    for array, width in zip(arrays, widths, strict=True):
        column = np.ascontiguousarray(incoming[:, start:start + width])
        received.append(column.view(array.dtype).reshape(total, *array.shape[1:]))
        start += width
    return received
