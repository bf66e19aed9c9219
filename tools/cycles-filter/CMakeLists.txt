find_package(CLI11 CONFIG REQUIRED)
add_executable(cycles-filter main.cpp bench.cpp plots.cpp)
# Uses only the C API (through filter.hpp).
target_link_libraries(cycles-filter PRIVATE libfilter::filter CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(cycles-filter PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS cycles-filter RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
