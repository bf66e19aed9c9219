# libFuzzer targets, in a clang build with LIBFILTER_FUZZ=ON (tests/run.sh makes one): each
# runs for a bounded number of inputs from its seed corpus of real Cycles files.
foreach(target fuzz_exr fuzz_params)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE libfilter::filter)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
foreach(pair "fuzz_exr:corpus_exr:1500" "fuzz_params:corpus_params:20000")
  string(REPLACE ":" ";" p ${pair})
  list(GET p 0 target)
  list(GET p 1 corpus)
  list(GET p 2 runs)
  add_test(NAME ${target}_run
    COMMAND ${CMAKE_COMMAND} -E env TMPDIR=${CMAKE_CURRENT_BINARY_DIR}
            sh -c "mkdir -p ${CMAKE_CURRENT_BINARY_DIR}/${corpus}_new && exec $<TARGET_FILE:${target}> -runs=${runs} -max_total_time=60 -rss_limit_mb=4096 ${CMAKE_CURRENT_BINARY_DIR}/${corpus}_new ${CMAKE_CURRENT_SOURCE_DIR}/${corpus}")
  set_tests_properties(${target}_run PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
