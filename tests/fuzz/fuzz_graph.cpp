// libFuzzer target: the motion-graph file parser (the loader's part that reads the file). The fuzzer's bytes become the body of a file
// whose checksum is made valid, so that mutations reach the parser behind the checksum.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "host/util/error.h"
#include "host/graph/graph_file.h"
#include "host/graph/motion_graph.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string body(reinterpret_cast<const char*>(data), size);
  // Keep the magic so that the parser is reached (the magic check itself is trivial).
  if (body.size() < 8 || std::memcmp(body.data(), "DGRAPH\r\n", 8) != 0) body = std::string("DGRAPH\r\n", 8) + body;
  const uint64_t h = dg::fnv1a(body.data(), body.size());
  body.append(reinterpret_cast<const char*>(&h), 8);
  try {
    (void)dg::parse_motion_graph_file(body, "fuzz.dgraph");
  } catch (const dg::Error&) {
  }
  return 0;
}
