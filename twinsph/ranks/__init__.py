"""Domain decomposition over MPI: one slab of the domain per rank (docs/steps/12-ranks.md).

Run any scene on several processes with `mpiexec -n R twinsph run CASE --backend parallel`
(or `reference`); under one process nothing here is imported. The modules, one idea each:

`world`          how many ranks there are (from the launcher's environment), the
                 communicator, and the stop of every rank when one fails
`transport`      rows of NumPy arrays sent between ranks (MPI Alltoallv)
`decomposition`  the slabs: cut positions that balance the particle counts
`halo`           which rows a rank copies to its neighbours, and their refresh
`backend`        the stages of the multi-core backend over a rank's own rows, with halos
`output`         run.json and snapshots written by rank 0 from the gathered state
"""
