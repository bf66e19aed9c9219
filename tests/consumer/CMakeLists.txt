# A downstream project: find_package(libfilter) and denoise a render through filter.hpp.
cmake_minimum_required(VERSION 3.20)
project(libfilter_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(libfilter 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE libfilter::filter)
