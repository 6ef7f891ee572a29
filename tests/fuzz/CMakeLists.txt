# Fuzz targets (libFuzzer): configure with CC=clang-14 CXX=clang++-14 -DDANCEGRAPH_FUZZ=ON.
foreach(t fuzz_bvh fuzz_audio fuzz_graph)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE dancegraph_lib)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
