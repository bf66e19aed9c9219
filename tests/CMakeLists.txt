find_package(GTest CONFIG REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
# The render tests need Blender 3.4 (tools/install-deps.sh installs it); without it only the
# unit tests are built.
find_program(BLENDER blender)

set(FIXTURES ${CMAKE_CURRENT_BINARY_DIR}/renders)

# Two kinds of test, labelled so:
#   unit    no Blender, no render: ctest -L unit runs them on a machine without Blender;
#   render  real Cycles renders, made by Blender headless once per build tree
#           (render_fixtures.sh), or Blender itself (the add-on).

# lf_gtest(DIR NAME LIBS...): DIR/NAME.cpp, linked with LIBS (filter_core for the internals,
# libfilter::filter for the C API).
function(lf_gtest dir name)
  add_executable(${name} ${dir}/${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  add_test(NAME ${name} COMMAND ${name})
  if(dir STREQUAL "render")
    target_compile_definitions(${name} PRIVATE LF_FIXTURES="${FIXTURES}")
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600 LABELS render)
  else()
    set_tests_properties(${name} PROPERTIES TIMEOUT 300 LABELS unit)
  endif()
endfunction()

lf_gtest(unit test_passes filter_core)
lf_gtest(unit test_metrics filter_core)
lf_gtest(unit test_bilateral filter_core)
lf_gtest(unit test_fast_math filter_core)
lf_gtest(unit test_parameters filter_core)
lf_gtest(unit test_auto filter_core)
lf_gtest(unit test_light_return filter_core)
lf_gtest(unit test_regression filter_core)
lf_gtest(unit test_exr_zip filter_core)
lf_gtest(unit test_reprojection filter_core)
lf_gtest(unit test_header_note filter_core)
lf_gtest(unit test_buffer_pool filter_core)
lf_gtest(unit test_parameter_api libfilter::filter)

# docs/api.md is what the library lists (cycles-filter params --markdown).
add_test(NAME test_api_doc
  COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:cycles-filter> -DDOC=${CMAKE_SOURCE_DIR}/docs/api.md
          -P ${CMAKE_CURRENT_SOURCE_DIR}/unit/check_api_doc.cmake)
set_tests_properties(test_api_doc PROPERTIES TIMEOUT 60 LABELS unit)

# The Flamenco job type compiles its tasks for a frame range (node stands in for the Manager).
find_program(NODE node)
if(NODE)
  add_test(NAME test_flamenco_job
    COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/farm/test_flamenco_job.js
            ${CMAKE_SOURCE_DIR}/farm/flamenco/cycles_filter_render.js $<TARGET_FILE:cycles-filter>)
  set_tests_properties(test_flamenco_job PROPERTIES TIMEOUT 60 LABELS unit)
else()
  message(STATUS "node not found: test_flamenco_job is not built")
endif()

if(NOT BLENDER)
  message(STATUS "Blender not found: building the unit tests only (ctest -L unit)")
  return()
endif()

add_test(NAME render_fixtures COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/render_fixtures.sh ${FIXTURES})
set_tests_properties(render_fixtures PROPERTIES FIXTURES_SETUP renders TIMEOUT 600 LABELS render)

lf_gtest(render test_exr_io filter_core PkgConfig::OIIO)
lf_gtest(render test_filters filter_core)
lf_gtest(render test_robustness filter_core PkgConfig::OIIO)
lf_gtest(render test_reprojection_render filter_core)
lf_gtest(render test_api libfilter::filter PkgConfig::OIIO)
lf_gtest(render test_stress libfilter::filter)
lf_gtest(render test_image_api libfilter::filter PkgConfig::OIIO)

# The CLI end to end on real renders, and Blender loading its output back.
add_test(NAME test_cli
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py
          $<TARGET_FILE:cycles-filter> ${FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
set_tests_properties(test_cli PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600 LABELS render)

# Two half renders (sample_offset 0 and N/2) denoised as one: their mean, their variance,
# and the halves refused that are not two halves of one render.
add_test(NAME test_halves
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_halves.py
          $<TARGET_FILE:cycles-filter> ${FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/halves_out)
set_tests_properties(test_halves PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600 LABELS render)

# A window of frames on real animations: convergence, ghosts, fallbacks, shards and resume.
add_test(NAME test_temporal
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_temporal.py
          $<TARGET_FILE:cycles-filter> ${FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/temporal_out)
set_tests_properties(test_temporal PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600 LABELS render)

# The whole job under faults: compressions, a full disk, a kill mid-write, a replaced input.
add_test(NAME test_faults
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_faults.py
          $<TARGET_FILE:cycles-filter> ${FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/faults_out)
set_tests_properties(test_faults PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 900 LABELS render)



# find_package(libfilter) in a downstream project, against a real install.
add_test(NAME test_consumer
  COMMAND ${CMAKE_COMMAND}
          -DBUILD_DIR=${CMAKE_BINARY_DIR}
          -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
          -DFIXTURE=${FIXTURES}/box_4spp.exr
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(test_consumer PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600 LABELS "render;host_process")

# The Blender add-on, in the real Blender, headless, installed from its zip.
add_test(NAME test_addon
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_addon.py
          ${CMAKE_BINARY_DIR}/blender_addon/cycles_filter.zip $<TARGET_FILE:cycles-filter>
          ${CMAKE_CURRENT_BINARY_DIR}/addon_out)
# Blender loads libfilter.so into itself: not under a sanitizer's instrumented build.
set_tests_properties(test_addon PROPERTIES TIMEOUT 900 LABELS "render;host_process")

# cycles-filter bench --quick: every output well formed, and resuming.
add_test(NAME test_bench
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_bench.py
          $<TARGET_FILE:cycles-filter> ${FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/bench_out)
set_tests_properties(test_bench PROPERTIES FIXTURES_REQUIRED renders TIMEOUT 600 LABELS render)
