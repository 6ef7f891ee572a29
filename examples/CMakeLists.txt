# A program that uses dancegraph as a library, built against an installed package:
#   cmake -S examples -B build-example -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-example
cmake_minimum_required(VERSION 3.25)
project(dancegraph_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(dancegraph 0.1 REQUIRED)
add_executable(dance_song dance_song.cpp)
target_link_libraries(dance_song PRIVATE dancegraph::dancegraph)
