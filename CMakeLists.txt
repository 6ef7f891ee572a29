cmake_minimum_required(VERSION 3.25)
project(dancegraph VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Every layer also goes into the shared libdancegraph.so (host/api).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(GNUInstallDirs)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

option(DANCEGRAPH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DANCEGRAPH_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
option(DANCEGRAPH_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(DANCEGRAPH_BENCH "Build the benchmarks (bench/, needs FFTW and OpenBLAS)" ON)

if(DANCEGRAPH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DANCEGRAPH_FUZZ)
  # Coverage instrumentation and sanitizers for the whole library; the fuzz targets add the driver,
  # and the tests of the same tree run under the sanitizers (scripts/build-sanitized).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DANCEGRAPH_NATIVE AND NOT DANCEGRAPH_SANITIZE AND NOT DANCEGRAPH_FUZZ)
  add_compile_options(-march=native)
endif()

find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Vulkan REQUIRED)
find_package(glslang CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(glm CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(TinyGLTF REQUIRED)  # Debian's libtinygltf-dev: a shared library with a CMake config
find_package(assimp REQUIRED)    # Debian's libassimp-dev: rigs in FBX, COLLADA and the other formats it reads
find_package(MPI REQUIRED COMPONENTS C)  # Open MPI: the distributed graph build (host/dist)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libavfilter libavutil libswresample libswscale)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

include(cmake/PatchVkFFT.cmake)
include(cmake/EmbedShaders.cmake)

# GCC 12 reports false maybe-uninitialized warnings inside its own AVX-512 intrinsics when
# inlining Eigen kernels, and false -Wrestrict warnings inside std::string at -O3 (GCC bug 105329);
# everything else stays on.
set(DG_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-missing-field-initializers)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND DG_WARNINGS -Wno-maybe-uninitialized -Wno-restrict)
endif()

embed_shaders(dancegraph_shaders
  shaders/similarity.comp
  shaders/onset.comp
  shaders/stft_frames.comp
  shaders/power_spectrum.comp
  shaders/path_score.comp
  shaders/tile_maxima.comp)

# Every file compiles with the same options (warnings, OpenMP, GLM's xyzw-only swizzles).
add_library(dg_common INTERFACE)
target_include_directories(dg_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(dg_common INTERFACE ${DG_WARNINGS})
target_compile_definitions(dg_common INTERFACE GLM_FORCE_XYZW_ONLY)
target_link_libraries(dg_common INTERFACE OpenMP::OpenMP_CXX Threads::Threads Eigen3::Eigen glm::glm
  nlohmann_json::nlohmann_json)

# One target per layer; each links only the layers before it (DESIGN.md), and
# scripts/check-layers (a test) checks that the includes agree.
function(dg_layer name)
  cmake_parse_arguments(L "" "" "DIRS;DEPS;EXCLUDE" ${ARGN})
  set(srcs)
  foreach(d ${L_DIRS})
    file(GLOB dir_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/*.cpp)
    list(APPEND srcs ${dir_srcs})
  endforeach()
  foreach(x ${L_EXCLUDE})
    list(REMOVE_ITEM srcs ${CMAKE_CURRENT_SOURCE_DIR}/${x})
  endforeach()
  add_library(${name} STATIC ${srcs})
  target_link_libraries(${name} PUBLIC dg_common ${L_DEPS})
endfunction()

dg_layer(dg_util DIRS host/util)
dg_layer(dg_compute DIRS compute DEPS dg_util EXCLUDE compute/backend_select.cpp)

# The Vulkan backend: the only target that sees Vulkan. VkFFT is one huge header: it lives alone
# in its own translation unit, without our warnings.
add_library(dancegraph_vkfft OBJECT compute/vulkan/vkfft_spectrogram.cpp)
target_include_directories(dancegraph_vkfft BEFORE PRIVATE ${VKFFT_PATCHED_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dancegraph_vkfft PRIVATE VKFFT_BACKEND=0)
target_link_libraries(dancegraph_vkfft PRIVATE Vulkan::Vulkan glslang::glslang glslang::SPIRV OpenMP::OpenMP_CXX)
set_target_properties(dancegraph_vkfft PROPERTIES POSITION_INDEPENDENT_CODE ON)
file(GLOB DG_VULKAN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compute/vulkan/*.cpp)
list(REMOVE_ITEM DG_VULKAN_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/compute/vulkan/vkfft_spectrogram.cpp)
add_library(dg_vulkan STATIC ${DG_VULKAN_SOURCES} $<TARGET_OBJECTS:dancegraph_vkfft>)
target_link_libraries(dg_vulkan PUBLIC dg_compute PRIVATE Vulkan::Vulkan glslang::glslang glslang::SPIRV
  glslang::glslang-default-resource-limits ${CMAKE_DL_LIBS})
add_dependencies(dg_vulkan dancegraph_shaders)
target_include_directories(dg_vulkan PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/shaders)
# The backend selector: CPU or Vulkan, through compute/devices.h and compute/backend.h only.
add_library(dg_backends STATIC compute/backend_select.cpp)
target_link_libraries(dg_backends PUBLIC dg_compute PRIVATE dg_vulkan)

dg_layer(dg_io DIRS host/io DEPS dg_util PkgConfig::FFMPEG)
target_link_libraries(dg_io PRIVATE TinyGLTF::TinyGLTF assimp::assimp)
dg_layer(dg_assets DIRS assets DEPS dg_io)
dg_layer(dg_motion DIRS host/motion DEPS dg_io)
dg_layer(dg_music DIRS host/music DEPS dg_compute dg_io)
dg_layer(dg_graph DIRS host/graph DEPS dg_compute dg_motion)
dg_layer(dg_synth DIRS host/synth DEPS dg_graph dg_music)
target_link_libraries(dg_synth PRIVATE TinyGLTF::TinyGLTF)
dg_layer(dg_render DIRS render DEPS dg_motion dg_io PkgConfig::FFMPEG ${CMAKE_DL_LIBS})

# The rasterizer's per-pixel loops vectorise only when floor() and sqrt() may ignore FP traps
# and errno (nothing in it reads either).
set(DG_RASTERIZER_OPTIONS -fno-math-errno -fno-trapping-math)
if(DANCEGRAPH_FUZZ)
  # clang 14 miscompiles the capsule pass (half of each capsule vanishes in a staircase) when
  # libFuzzer's coverage instrumentation, ASan and UBSan are all on at -O2 with OpenMP; any two of
  # them, and the uninstrumented build, render it right. No fuzz target reaches the rasterizer, so
  # it goes without coverage and keeps both sanitizers.
  list(APPEND DG_RASTERIZER_OPTIONS -fno-sanitize=fuzzer-no-link)
endif()
set_source_files_properties(render/rasterizer.cpp PROPERTIES COMPILE_OPTIONS "${DG_RASTERIZER_OPTIONS}")

# OpenImageIO, with the ~260 shared libraries Debian builds it with, is loaded only when an image
# is written: a module beside the program (render/oiio_module/), so that start-up stays fast.
add_library(dancegraph_oiio MODULE render/oiio_module/oiio_writer.cpp)
target_include_directories(dancegraph_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(dancegraph_oiio PRIVATE ${DG_WARNINGS})
target_link_libraries(dancegraph_oiio PRIVATE PkgConfig::OIIO)
set_target_properties(dancegraph_oiio PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  OUTPUT_NAME dancegraph_oiio)
file(RELATIVE_PATH DG_BIN_TO_LIBDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR})
target_compile_definitions(dg_render PRIVATE DG_OIIO_MODULE_NAME="$<TARGET_FILE_NAME:dancegraph_oiio>"
  DG_OIIO_MODULE_BUILD_PATH="$<TARGET_FILE:dancegraph_oiio>" DG_BIN_TO_LIBDIR="${DG_BIN_TO_LIBDIR}")
add_dependencies(dg_render dancegraph_oiio)

dg_layer(dg_pipeline DIRS host/pipeline DEPS dg_synth dg_render dg_assets dg_backends)
dg_layer(dg_dist DIRS host/dist DEPS dg_graph MPI::MPI_C)
dg_layer(dg_cli DIRS host/cli DEPS dg_pipeline dg_dist EXCLUDE host/cli/main.cpp)

# Everything, for the tests, the benchmarks and the fuzz targets.
add_library(dancegraph_lib INTERFACE)
target_link_libraries(dancegraph_lib INTERFACE dg_cli)

add_executable(dancegraph host/cli/main.cpp)
target_link_libraries(dancegraph PRIVATE dg_cli)

# The library to link (README, "As a library"): one shared object holding every layer that
# exports only the dancegraph:: API of host/api/dancegraph.h (a version script), installed with
# that header, the OpenImageIO module beside it, the program, and a CMake package config.
add_library(dancegraph_shared SHARED host/api/dancegraph.cpp)
target_link_libraries(dancegraph_shared PRIVATE dg_pipeline)
target_compile_options(dancegraph_shared PRIVATE ${DG_WARNINGS})
target_compile_definitions(dancegraph_shared PRIVATE DG_VERSION="${PROJECT_VERSION}")
target_include_directories(dancegraph_shared PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_options(dancegraph_shared PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/host/api/exports.map)
# Every symbol resolved at link time; clang's sanitizer runtime, though, is linked into programs only.
if(NOT DANCEGRAPH_FUZZ)
  target_link_options(dancegraph_shared PRIVATE -Wl,--no-undefined)
endif()
set_target_properties(dancegraph_shared PROPERTIES OUTPUT_NAME dancegraph EXPORT_NAME dancegraph
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/api/exports.map)
install(TARGETS dancegraph_shared EXPORT dancegraphTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS dancegraph_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS dancegraph RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES host/api/dancegraph.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dancegraph)
install(EXPORT dancegraphTargets NAMESPACE dancegraph:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dancegraph)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/dancegraphConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/dancegraphConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dancegraph)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dancegraphConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dancegraphConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/dancegraphConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dancegraph)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(DANCEGRAPH_BENCH)
  add_subdirectory(bench)
endif()
if(DANCEGRAPH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
