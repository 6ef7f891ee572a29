find_package(GTest REQUIRED)
# One folder per layer, mirroring the source tree; support/ holds the shared helpers.
file(GLOB_RECURSE DG_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER DG_TEST_SOURCES EXCLUDE REGEX "/fuzz/")
add_executable(dancegraph_tests ${DG_TEST_SOURCES} support/test_support.cpp support/test_signals.cpp support/midi_truth.cpp)
target_compile_options(dancegraph_tests PRIVATE ${DG_WARNINGS})
target_link_libraries(dancegraph_tests PRIVATE dancegraph_lib PkgConfig::OIIO GTest::gtest GTest::gtest_main)
target_include_directories(dancegraph_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(dancegraph_tests PRIVATE
  DG_SOURCE_DIR="${CMAKE_SOURCE_DIR}" DG_BINARY="$<TARGET_FILE:dancegraph>" DG_WEB_DIR="${CMAKE_BINARY_DIR}/web")
target_link_libraries(dancegraph_tests PRIVATE TinyGLTF::TinyGLTF assimp::assimp)

# The clients the glTF tests check outputs with (tests/web: the Khronos glTF Validator, three.js,
# playwright-core), installed from npm into build/web. Offline, the build goes on without them and
# those tests skip (outside CI) or fail (under CI=true).
find_program(DG_NPM npm)
if(DG_NPM)
  set(DG_WEB ${CMAKE_BINARY_DIR}/web)
  foreach(f package.json package-lock.json validate_gltf.mjs play_gltf.mjs play_video.mjs read_bvh.mjs)
    configure_file(${CMAKE_CURRENT_SOURCE_DIR}/web/${f} ${DG_WEB}/${f} COPYONLY)
  endforeach()
  add_custom_command(OUTPUT ${DG_WEB}/node_modules/.dancegraph-installed
    COMMAND ${CMAKE_COMMAND} -DNPM=${DG_NPM} -DDIR=${DG_WEB} -P ${CMAKE_SOURCE_DIR}/cmake/NpmInstall.cmake
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/package.json ${CMAKE_CURRENT_SOURCE_DIR}/web/package-lock.json
    COMMENT "Installing the glTF Validator, three.js and playwright-core into ${DG_WEB}")
  add_custom_target(dancegraph_web_checks ALL DEPENDS ${DG_WEB}/node_modules/.dancegraph-installed)
endif()
add_dependencies(dancegraph_tests dancegraph)
include(GoogleTest)
# Each test runs in its own process with validation layers on where installed.
gtest_discover_tests(dancegraph_tests
  DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "DANCEGRAPH_VALIDATION=1;XDG_RUNTIME_DIR=/tmp;LP_NUM_THREADS=2" TIMEOUT 600)
# The layering rules of DESIGN.md on every include (and the check's own self-test).
add_test(NAME layers.IncludesFollowTheLayers COMMAND python3 ${CMAKE_SOURCE_DIR}/scripts/check-layers ${CMAKE_SOURCE_DIR})
# The library as a user gets it: installed into a temporary prefix, examples/ built against it.
add_test(NAME install.ExampleBuildsAndRunsAgainstTheInstalledPackage
  COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-install ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(install.ExampleBuildsAndRunsAgainstTheInstalledPackage PROPERTIES TIMEOUT 600)
# No function in host/ or render/ longer than 100 lines (universal-ctags' measure).
add_test(NAME layers.FunctionsFitOnAScreen COMMAND python3 ${CMAKE_SOURCE_DIR}/scripts/check-function-length ${CMAKE_SOURCE_DIR} 100)
