find_package(CLI11 CONFIG REQUIRED)
add_executable(cycles-filter
  main.cpp
  denoise_command.cpp
  frame_sequence.cpp
  jobs.cpp
  open_frames.cpp
  params_command.cpp
  filter_options.cpp
  bench/bench_command.cpp
  bench/ladder.cpp
  bench/journal.cpp
  bench/measure.cpp
  bench/report.cpp
  bench/plots.cpp)
target_include_directories(cycles-filter PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Uses only the C API (through filter.hpp).
target_link_libraries(cycles-filter PRIVATE libfilter::filter CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(cycles-filter PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS cycles-filter RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
