# filter_core: the pass model, the pipeline, the filters and the metrics (internal, static,
# linked into the tests). filter: the shared library with the C API, the one door the CLI and
# the add-on use.
add_library(filter_core STATIC
  src/core/buffer_pool.cpp
  src/core/image.cpp
  src/core/value_scan.cpp
  src/simd/dispatch.cpp
  src/cycles/pass_names.cpp
  src/cycles/plan.cpp
  src/cycles/recombine.cpp
  src/cycles/exr_chunks.cpp
  src/cycles/exr_zip.cpp
  src/cycles/exr_io.cpp
  src/cycles/half_renders.cpp
  src/cycles/output_layout.cpp
  src/cycles/header_note.cpp
  src/cycles/oiio_module.cpp
  src/pipeline/guides.cpp
  src/pipeline/half_variance.cpp
  src/pipeline/reprojection.cpp
  src/pipeline/camera_motion.cpp
  src/pipeline/temporal_window.cpp
  src/pipeline/features.cpp
  src/pipeline/statistics.cpp
  src/pipeline/repair.cpp
  src/pipeline/noise.cpp
  src/pipeline/fireflies.cpp
  src/pipeline/term_mask.cpp
  src/pipeline/light_return.cpp
  src/pipeline/shared_guides.cpp
  src/pipeline/view_layer_loader.cpp
  src/pipeline/view_layer_denoiser.cpp
  src/filters/settings.cpp
  src/filters/run_filter.cpp
  src/filters/bilateral.cpp
  src/filters/separable.cpp
  src/filters/atrous.cpp
  src/filters/regression.cpp
  src/filters/manifold.cpp
  src/filters/auto.cpp
  src/quality/metrics.cpp
  src/quality/preview.cpp)
target_include_directories(filter_core PUBLIC src ${CMAKE_CURRENT_BINARY_DIR}/include)
# OpenImageIO's utilities only (TypeDesc): its image library, with the codecs it loads, is
# the module below, opened where a file needs it (cycles/oiio_module.h).
target_link_libraries(filter_core PUBLIC OpenImageIOUtil PkgConfig::OPENEXR PkgConfig::DEFLATE PkgConfig::ISAL PkgConfig::OCIO TBB::tbb)
target_compile_definitions(filter_core PRIVATE
  LIBFILTER_MODULE_BUILD_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  LIBFILTER_MODULE_INSTALL_DIR="${CMAKE_INSTALL_FULL_LIBDIR}")
add_dependencies(filter_core filter_oiio)
target_link_libraries(filter_core PRIVATE nlohmann_json::nlohmann_json)  # the camera note
# -O3 lets GCC vectorise the planar row loops; no -march: builds run on any x86-64.
# No -ffast-math: results stay IEEE and identical whatever the thread count; these two only
# let GCC if-convert and vectorise the exp and sqrt loops.
target_compile_options(filter_core PRIVATE $<$<CONFIG:Release>:-O3> -fno-trapping-math -fno-math-errno)

# libfilter_oiio.so: tiled and multi-part EXRs and PNG previews through OpenImageIO, beside
# libfilter.so (in the build tree too: the tests open it there).
add_library(filter_oiio MODULE src/cycles/oiio_backend.cpp)
target_include_directories(filter_oiio PRIVATE src)
target_link_libraries(filter_oiio PRIVATE PkgConfig::OIIO)
set_target_properties(filter_oiio PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
install(TARGETS filter_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# The version, from project(): the one place it is written.
configure_file(cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/libfilter/version.h @ONLY)

add_library(filter SHARED
  src/api/errors.cpp
  src/api/pass_set_api.cpp
  src/api/filter_api.cpp
  src/api/parameter_api.cpp
  src/api/report.cpp)
add_library(libfilter::filter ALIAS filter)
target_include_directories(filter PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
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
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/libfilter/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/libfilter)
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
