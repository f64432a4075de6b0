"""Rows of NumPy arrays sent between ranks: one MPI Alltoallv per array.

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
    `exchange_counts` when the caller has them (a halo refresh), else exchanged here.
    """
    rows_to = [np.empty(0, np.int64) if s == comm.rank else np.asarray(rows, np.int64)
               for s, rows in enumerate(rows_to)]
    counts = np.array([len(rows) for rows in rows_to], np.int64)
    if received_counts is None:
        received_counts = exchange_counts(comm, counts)
    order = np.concatenate(rows_to) if rows_to else np.empty(0, np.int64)
    received = []
    for array in arrays:
        row_size = int(np.prod(array.shape[1:], dtype=np.int64))
        outgoing = np.ascontiguousarray(array[order])
        incoming = np.empty((int(received_counts.sum()), *array.shape[1:]), array.dtype)
        comm.Alltoallv([outgoing, counts * row_size], [incoming, received_counts * row_size])
        received.append(incoming)
    return received
