"""Several MPI ranks: the optional mpi4py (`femdem.parallel.mpi`), cutting a packing into ranks along its
space-filling curve (`femdem.parallel.partition`) and the DEM step over ranks with the numbers of one process
(`femdem.parallel.dem`)."""
