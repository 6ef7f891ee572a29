cmake_minimum_required(VERSION 3.25)
project(dancegraph VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

option(DANCEGRAPH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DANCEGRAPH_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
option(DANCEGRAPH_FUZZ "Build libFuzzer targets (needs clang)" OFF)

if(DANCEGRAPH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DANCEGRAPH_FUZZ)
  # Coverage instrumentation and sanitizers for the whole library; the targets add the driver.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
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
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswresample libswscale)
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
  shaders/path_score.comp)

file(GLOB_RECURSE DG_SOURCES CONFIGURE_DEPENDS
  compute/*.cpp host/*.cpp render/*.cpp assets/*.cpp)
list(REMOVE_ITEM DG_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/host/cli/main.cpp)
list(REMOVE_ITEM DG_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/compute/vulkan/vkfft_spectrogram.cpp)
list(FILTER DG_SOURCES EXCLUDE REGEX "/render/oiio_module/")

# VkFFT is one huge header: it lives alone in its own translation unit, without our warnings.
add_library(dancegraph_vkfft OBJECT compute/vulkan/vkfft_spectrogram.cpp)
target_include_directories(dancegraph_vkfft BEFORE PRIVATE ${VKFFT_PATCHED_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dancegraph_vkfft PRIVATE VKFFT_BACKEND=0)
target_link_libraries(dancegraph_vkfft PRIVATE Vulkan::Vulkan glslang::glslang glslang::SPIRV)
set_target_properties(dancegraph_vkfft PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The rasterizer's per-pixel loops vectorise only when floor() and sqrt() may ignore FP traps
# and errno (nothing in it reads either).
set_source_files_properties(render/rasterizer.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

# OpenImageIO, with the ~260 shared libraries Debian builds it with, is loaded only when an image
# is written: a module beside the program (render/oiio_module/), so that start-up stays fast.
add_library(dancegraph_oiio MODULE render/oiio_module/oiio_writer.cpp)
target_include_directories(dancegraph_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(dancegraph_oiio PRIVATE ${DG_WARNINGS})
target_link_libraries(dancegraph_oiio PRIVATE PkgConfig::OIIO)
set_target_properties(dancegraph_oiio PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  OUTPUT_NAME dancegraph_oiio)

add_library(dancegraph_lib STATIC ${DG_SOURCES} $<TARGET_OBJECTS:dancegraph_vkfft>)
target_include_directories(dancegraph_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(dancegraph_lib PRIVATE ${DG_WARNINGS})
add_dependencies(dancegraph_lib dancegraph_shaders)
target_include_directories(dancegraph_lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/shaders)
target_link_libraries(dancegraph_lib PUBLIC
  Vulkan::Vulkan glslang::glslang glslang::SPIRV glslang::glslang-default-resource-limits
  Eigen3::Eigen glm::glm nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX Threads::Threads
  PkgConfig::FFMPEG ${CMAKE_DL_LIBS})
target_compile_definitions(dancegraph_lib PUBLIC GLM_FORCE_XYZW_ONLY)
target_compile_definitions(dancegraph_lib PRIVATE DG_OIIO_MODULE_NAME="$<TARGET_FILE_NAME:dancegraph_oiio>"
  DG_OIIO_MODULE_BUILD_PATH="$<TARGET_FILE:dancegraph_oiio>")
add_dependencies(dancegraph_lib dancegraph_oiio)

add_executable(dancegraph host/cli/main.cpp)
target_compile_options(dancegraph PRIVATE ${DG_WARNINGS})
target_link_libraries(dancegraph PRIVATE dancegraph_lib)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
add_subdirectory(bench)
if(DANCEGRAPH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
