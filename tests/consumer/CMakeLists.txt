# A tiny program that uses suhmo as a library, built two ways by scripts/test_consumer.sh:
#   -DSUHMO_CONSUMER_MODE=subdir   add_subdirectory() of the source tree (targets suhmo::f32, ...)
#   -DSUHMO_CONSUMER_MODE=package  find_package(suhmo) of an installed copy (CMAKE_PREFIX_PATH)
# Both spell the targets the same way: suhmo::f32 (float32 engine + models), suhmo::f64,
# suhmo::common (file formats, data, metrics, media).
cmake_minimum_required(VERSION 3.25)
project(suhmo_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(SUHMO_CONSUMER_MODE "package" CACHE STRING "subdir | package")
if(SUHMO_CONSUMER_MODE STREQUAL "subdir")
  set(SUHMO_SOURCE_DIR "${CMAKE_CURRENT_LIST_DIR}/../.." CACHE PATH "suhmo source tree")
  set(SUHMO_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  add_subdirectory(${SUHMO_SOURCE_DIR} suhmo EXCLUDE_FROM_ALL)
elseif(SUHMO_CONSUMER_MODE STREQUAL "package")
  find_package(suhmo 0.1 REQUIRED CONFIG)
else()
  message(FATAL_ERROR "SUHMO_CONSUMER_MODE must be subdir or package, got '${SUHMO_CONSUMER_MODE}'")
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE suhmo::f32)
# The installed package adds -march=native itself when suhmo was built with SUHMO_NATIVE; in the
# source tree that flag stays private to suhmo's own targets, so code that shares Eigen objects
# with the library (different vector widths = different allocation alignment) adds it here.
if(SUHMO_CONSUMER_MODE STREQUAL "subdir" AND SUHMO_NATIVE)
  get_target_property(_opts suhmo_common INTERFACE_COMPILE_OPTIONS)
  if(NOT _opts MATCHES "-march=native")
    target_compile_options(consumer PRIVATE -march=native)
  endif()
endif()
