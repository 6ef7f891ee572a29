// The distributed graph build: `mpirun -n 2 dancegraph graph` writes the same .dgraph, byte for
// byte, as one process, prints how the tiles were split, and a rank's error ends every rank with
// a clear message instead of leaving the others waiting.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "assets/demo_motion.h"
#include "host/io/bvh.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// mpirun as this machine allows it: as root only when told so, and more ranks than cores. Under
// the sanitizers the ranks do not check leaks: Open MPI unloads its components in MPI_Finalize,
// and what they keep is then reported from "<unknown module>", which no suppression can name
// (the same graph code is leak-checked by the one-process tests).
std::string mpirun(int ranks, const std::string& args) {
  const char* asan = std::getenv("ASAN_OPTIONS");
  return "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1 ASAN_OPTIONS=" +
         std::string(asan ? asan : "") + ":detect_leaks=0 timeout 300 mpirun --oversubscribe -x ASAN_OPTIONS -n " +
         std::to_string(ranks) + " " + DG_BINARY + " " + args;
}

int run(const std::string& cmd, std::string& out) {
  FILE* f = ::popen((cmd + " 2>&1").c_str(), "r");
  out.clear();
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  const int status = ::pclose(f);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool have_mpirun() {
  if (std::system("command -v mpirun > /dev/null") == 0) return true;
  if (test::in_ci()) ADD_FAILURE() << "CI=true but mpirun (openmpi-bin) is missing";
  return false;
}

TEST(Mpi, OneToFourRanksWriteTheSameGraphAsOneProcess) {
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed";
  const std::string dir = test::temp_dir("mpi");
  std::filesystem::create_directories(dir + "/clips");
  for (auto& c : assets::make_demo_motion_library()) write_bvh(dir + "/clips/" + c.name + ".bvh", c.bvh);
  // Small tiles, so that the ranks share many: 1540 frames in tiles of 128 are 13 tile rows.
  const std::string args = "graph " + dir + "/clips --backend cpu --quiet --tile 128 -o " + dir;
  std::string out;
  ASSERT_EQ(run(std::string(DG_BINARY) + " " + args + "/one.dgraph", out), 0) << out;
  ASSERT_EQ(run(mpirun(2, args + "/two.dgraph"), out), 0) << out;
  EXPECT_NE(out.find("MPI: 2 ranks, tiles 46/45, imbalance 1.01"), std::string::npos) << out;
  EXPECT_EQ(out.find("wrote"), out.rfind("wrote")) << "only rank 0 writes:\n" << out;
  const std::string one = read_all(dir + "/one.dgraph");
  ASSERT_GT(one.size(), 1000u);
  EXPECT_TRUE(read_all(dir + "/two.dgraph") == one);
  for (int r : {1, 3, 4}) {
    const std::string file = dir + "/r" + std::to_string(r) + ".dgraph";
    ASSERT_EQ(run(mpirun(r, args + "/r" + std::to_string(r) + ".dgraph"), out), 0) << out;
    if (r > 1) {
      EXPECT_NE(out.find("MPI: " + std::to_string(r) + " ranks"), std::string::npos) << out;
    }
    EXPECT_TRUE(read_all(file) == one) << r << " ranks";
  }
}

TEST(Mpi, ARanksErrorEndsEveryRankWithItsMessage) {
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed";
  const std::string dir = test::temp_dir("mpi-bad");
  std::string out;
  const int rc = run(mpirun(2, "graph " + dir + "/missing --backend cpu -o " + dir + "/g.dgraph"), out);
  EXPECT_NE(rc, 0) << out;
  EXPECT_NE(rc, 124) << "the ranks hung: " << out;
  EXPECT_NE(out.find("missing"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/g.dgraph"));
}

// A clip missing on one rank's machine (here: rank 1 reads a folder without one of the clips) is
// caught before any tile is shared: every rank stops with the same clear error and rank 0 writes
// nothing, instead of merging candidates of two different libraries. (mpirun's MPMD form gives
// each rank its own command line.)
TEST(Mpi, RanksThatLoadedDifferentLibrariesStopWithAClearError) {
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed";
  const std::string dir = test::temp_dir("mpi-differ");
  std::filesystem::create_directories(dir + "/all");
  std::filesystem::create_directories(dir + "/fewer");
  const auto clips = assets::make_demo_motion_library();
  for (size_t i = 0; i < clips.size(); ++i) {
    write_bvh(dir + "/all/" + clips[i].name + ".bvh", clips[i].bvh);
    if (i > 0) write_bvh(dir + "/fewer/" + clips[i].name + ".bvh", clips[i].bvh);
  }
  const std::string out_file = dir + "/g.dgraph";
  const std::string tail = " --backend cpu --quiet --tile 128 -o " + out_file;
  std::string out;
  const int rc = run(mpirun(1, "graph " + dir + "/all" + tail) + " : -n 1 " + DG_BINARY + " graph " + dir + "/fewer" + tail, out);
  EXPECT_NE(rc, 0) << out;
  EXPECT_NE(rc, 124) << "the ranks hung: " << out;
  EXPECT_NE(out.find("(rank 0): error: the MPI ranks would not build the same graph"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(out_file));
}

}  // namespace
}  // namespace dg
