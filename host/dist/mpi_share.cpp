#include "host/dist/mpi_share.h"

// The C API only: Open MPI's deprecated C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>

#include <cstdlib>
#include <string>

#include "host/util/error.h"

namespace dg {
namespace {

bool started_by_mpirun() { return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK"); }

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw Error(ErrorKind::Internal, std::string("MPI: ") + what + " failed");
}

class MpiShare final : public TileShare {
 public:
  MpiShare() {
    int provided = 0;
    check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "initialisation");
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~MpiShare() override { MPI_Finalize(); }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  // Byte counts travel as ints: each rank's part must stay under 2 GiB (about 270 million candidates).
  std::vector<uint8_t> gather(const std::vector<uint8_t>& local) override {
    if (local.size() > static_cast<uint64_t>(INT32_MAX)) throw Error(ErrorKind::Internal, "MPI: a rank's candidates exceed 2 GiB");
    int mine = static_cast<int>(local.size());
    std::vector<int> counts(static_cast<size_t>(size_)), displs(static_cast<size_t>(size_));
    check(MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD), "gathering the counts");
    std::vector<uint8_t> all;
    if (rank_ == 0) {
      uint64_t total = 0;
      for (int r = 0; r < size_; ++r) displs[r] = static_cast<int>(total), total += static_cast<uint64_t>(counts[r]);
      if (total > static_cast<uint64_t>(INT32_MAX)) throw Error(ErrorKind::Internal, "MPI: the candidates exceed 2 GiB");
      all.resize(total);
    }
    check(MPI_Gatherv(local.data(), mine, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, 0, MPI_COMM_WORLD),
          "gathering the candidates");
    return all;
  }
  double max_all(double v) override {
    double out = v;
    check(MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD), "a maximum");
    return out;
  }
  double sum_all(double v) override {
    double out = v;
    check(MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD), "a sum");
    return out;
  }
  bool same_on_all(uint64_t v) override {
    uint64_t lo = v, hi = v;
    check(MPI_Allreduce(&v, &lo, 1, MPI_UINT64_T, MPI_MIN, MPI_COMM_WORLD), "a minimum");
    check(MPI_Allreduce(&v, &hi, 1, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD), "a maximum");
    return lo == hi;
  }

 private:
  int rank_ = 0, size_ = 1;
};

}  // namespace

std::unique_ptr<TileShare> mpi_share_from_environment() {
  if (!started_by_mpirun()) return nullptr;
  return std::make_unique<MpiShare>();
}

int mpi_local_rank() {
  const char* v = std::getenv("OMPI_COMM_WORLD_LOCAL_RANK");
  return v ? std::atoi(v) : -1;
}

void mpi_abort_all(int code) {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

}  // namespace dg
