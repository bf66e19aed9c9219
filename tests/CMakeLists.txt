find_package(GTest CONFIG REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(BLENDER blender REQUIRED)

set(FIXTURES ${CMAKE_CURRENT_BINARY_DIR}/renders)

# Real Cycles renders, made by Blender headless once per build tree (tests/render_fixtures.sh).
add_test(NAME render_fixtures
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/render_fixtures.sh ${FIXTURES})
set_tests_properties(render_fixtures PROPERTIES FIXTURES_SETUP renders TIMEOUT 600)

# Unit tests of the internals (link filter_core) and of the C API (link the shared library).
function(lf_gtest name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE LF_FIXTURES="${FIXTURES}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600)
endfunction()
lf_gtest(test_passes filter_core)
lf_gtest(test_exr_io filter_core)
lf_gtest(test_bilateral filter_core)
lf_gtest(test_filters filter_core)
lf_gtest(test_robustness filter_core)
lf_gtest(test_metrics filter_core)
lf_gtest(test_api libfilter::filter PkgConfig::OIIO)
lf_gtest(test_stress libfilter::filter)

# The CLI end to end on real renders, and Blender loading its output back.
add_test(NAME test_cli
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py
          $<TARGET_FILE:cycles-filter> ${FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
set_tests_properties(test_cli PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600)

# find_package(libfilter) in a downstream project, against a real install.
add_test(NAME test_consumer
  COMMAND ${CMAKE_COMMAND}
          -DBUILD_DIR=${CMAKE_BINARY_DIR}
          -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
          -DFIXTURE=${FIXTURES}/box_4spp.exr
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(test_consumer PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600 LABELS host_process)

# Speed: Google Benchmark, never a timed test (run by hand, see bench_filters.cpp).
if(LIBFILTER_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG REQUIRED)
  add_executable(bench_filters bench_filters.cpp)
  target_link_libraries(bench_filters PRIVATE filter_core benchmark::benchmark)
endif()

# The Blender add-on, in the real Blender, headless, installed from its zip.
add_test(NAME test_addon
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_addon.py
          ${CMAKE_BINARY_DIR}/blender_addon/cycles_filter.zip $<TARGET_FILE:cycles-filter>
          ${CMAKE_CURRENT_BINARY_DIR}/addon_out)
# Blender loads libfilter.so into itself: not under a sanitizer's instrumented build.
set_tests_properties(test_addon PROPERTIES TIMEOUT 900 LABELS host_process)

# cycles-filter bench --quick: every output well formed, and resuming.
add_test(NAME test_bench
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_bench.py
          $<TARGET_FILE:cycles-filter> ${FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/bench_out)
set_tests_properties(test_bench PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600)

