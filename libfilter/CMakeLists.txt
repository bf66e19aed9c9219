# filter_core: the pass model, filters and metrics (internal, static, linked into the tests).
# filter: the shared library with the C API, the one door the CLI and the add-on use.
add_library(filter_core STATIC
  src/atrous.cpp
  src/image.cpp
  src/auto.cpp
  src/bilateral.cpp
  src/fireflies.cpp
  src/manifold.cpp
  src/noise.cpp
  src/separable.cpp
  src/denoise.cpp
  src/exr_io.cpp
  src/guides.cpp
  src/metrics.cpp
  src/passes.cpp
  src/preview.cpp
  src/vec.cpp)
target_include_directories(filter_core PUBLIC src)
target_link_libraries(filter_core PUBLIC PkgConfig::OIIO PkgConfig::OCIO TBB::tbb)
# -O3 lets GCC vectorise the planar row loops; no -march: builds run on any x86-64.
# No -ffast-math: results stay IEEE and identical whatever the thread count; these two only
# let GCC if-convert and vectorise the exp and sqrt loops.
target_compile_options(filter_core PRIVATE $<$<CONFIG:Release>:-O3> -fno-trapping-math -fno-math-errno)

add_library(filter SHARED src/api.cpp)
add_library(libfilter::filter ALIAS filter)
target_include_directories(filter PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(filter PRIVATE filter_core nlohmann_json::nlohmann_json)
target_compile_definitions(filter PRIVATE LIBFILTER_BUILDING)
set_target_properties(filter PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  EXPORT_NAME filter
  INSTALL_RPATH "$ORIGIN")

install(TARGETS filter EXPORT libfilterTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/libfilter DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT libfilterTargets NAMESPACE libfilter::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libfilter)
include(CMakePackageConfigHelpers)
configure_package_config_file(libfilterConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/libfilterConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libfilter)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/libfilterConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/libfilterConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/libfilterConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libfilter)
