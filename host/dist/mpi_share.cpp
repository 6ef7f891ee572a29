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
  static constexpr int kCandidatesTag = 1;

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
  // Byte counts travel as ints: a message must stay under 2 GiB.
  void send_to_root(const std::vector<uint8_t>& bytes) override {
    if (bytes.size() > static_cast<uint64_t>(INT32_MAX)) throw Error(ErrorKind::Internal, "MPI: a message over 2 GiB");
    check(MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, 0, kCandidatesTag, MPI_COMM_WORLD),
          "sending candidates");
  }
  void receive_from(int from, std::vector<uint8_t>& bytes) override {
    MPI_Status status;
    check(MPI_Probe(from, kCandidatesTag, MPI_COMM_WORLD, &status), "waiting for candidates");
    int count = 0;
    check(MPI_Get_count(&status, MPI_BYTE, &count), "sizing candidates");
    bytes.resize(static_cast<size_t>(count));
    check(MPI_Recv(bytes.data(), count, MPI_BYTE, from, kCandidatesTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
          "receiving candidates");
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
