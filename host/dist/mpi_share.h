// The distributed graph build over MPI (Open MPI): `mpirun -n R dancegraph graph DIR -o LIB.dgraph`.
// Nothing of MPI runs unless the program was started by mpirun: a plain run stays one process.
#pragma once
#include <memory>

#include "host/graph/candidates.h"

namespace dg {

// Started by mpirun (its environment says so): MPI initialised, and a TileShare over every rank,
// which finalises MPI when destroyed. Otherwise nullptr.
std::unique_ptr<TileShare> mpi_share_from_environment();
// This rank's index among the ranks on its own machine (picks its GPU), or -1 outside mpirun.
int mpi_local_rank();
// Ends every rank with `code` (a rank's error must not leave the others waiting forever).
[[noreturn]] void mpi_abort_all(int code);

}  // namespace dg
