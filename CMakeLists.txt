cmake_minimum_required(VERSION 3.20)
project(cycles-filter VERSION 0.1.0 DESCRIPTION "Denoiser for Blender Cycles renders" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LIBFILTER_BUILD_TESTS "Build the tests" ON)
option(LIBFILTER_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)

include(GNUInstallDirs)
# Debian 12 puts OpenColorIO's CMake config outside the search path; pkg-config finds it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OCIO REQUIRED IMPORTED_TARGET OpenColorIO)
# OpenImageIO's CMake config names /usr/include/opencv4 (libopencv-dev) as an include path;
# pkg-config does not, so we need no OpenCV.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_library(OIIO_UTIL_LIBRARY OpenImageIO_Util REQUIRED HINTS ${OIIO_LIBRARY_DIRS})
add_library(OpenImageIOUtil INTERFACE)
target_link_libraries(OpenImageIOUtil INTERFACE ${OIIO_UTIL_LIBRARY})
target_include_directories(OpenImageIOUtil INTERFACE ${OIIO_INCLUDE_DIRS})
# OpenEXR Core (openexr.h) decodes and encodes the chunks of scanline files on every core.
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
# libdeflate and ISA-L (libisal-dev): OpenEXR's ZIP chunks, read and written faster than
# through zlib (cycles/exr_zip.h).
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
pkg_check_modules(ISAL REQUIRED IMPORTED_TARGET libisal)
find_package(TBB CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)

add_compile_options(-Wall -Wextra)

# LIBFILTER_SANITIZE=address,undefined or thread: an instrumented build of everything (tests/run.sh).
set(LIBFILTER_SANITIZE "" CACHE STRING "sanitizers to build with (address,undefined | thread)")
if(LIBFILTER_SANITIZE)
  add_compile_options(-fsanitize=${LIBFILTER_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${LIBFILTER_SANITIZE})
endif()
# LIBFILTER_FUZZ: a clang build of everything with libFuzzer coverage, and the fuzz targets.
option(LIBFILTER_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(LIBFILTER_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(libfilter)
add_subdirectory(tools/cycles-filter)
add_subdirectory(blender_addon)
if(LIBFILTER_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
elseif(LIBFILTER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LIBFILTER_BUILD_BENCHMARKS AND NOT LIBFILTER_FUZZ)
  add_subdirectory(benchmarks)
endif()
