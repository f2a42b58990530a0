cmake_minimum_required(VERSION 3.25)
project(suhmo VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------------------------
option(SUHMO_NATIVE "Optimise for the build machine's CPU (-march=native); turn off for portable binaries" ON)
option(SUHMO_WITH_MEDIA "Build landmark extraction (dlib + FFmpeg) and GIF output (giflib)" ON)
option(SUHMO_BUILD_TESTS "Build the Catch2 test suite" ON)
option(SUHMO_WITH_ONEDNN "Run the float32 build's large matrix products on oneDNN (libdnnl-dev) instead of Eigen" ON)
option(SUHMO_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# Data-parallel `suhmo train` under mpirun/srun (dist/): on by default when an MPI (Debian:
# libopenmpi-dev) is found; OFF builds exactly the single-process program.
# MPI's C API, from C++ (without the deprecated C++ bindings).
set(MPI_CXX_SKIP_MPICXX TRUE)
if(NOT DEFINED SUHMO_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
  set(SUHMO_MPI_DEFAULT ${MPI_CXX_FOUND})
else()
  set(SUHMO_MPI_DEFAULT OFF)
endif()
option(SUHMO_MPI "Data-parallel training on MPI (mpirun -np N suhmo train ...)" ${SUHMO_MPI_DEFAULT})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(cxxopts REQUIRED)
if(SUHMO_MPI)
  find_package(MPI COMPONENTS CXX)
  if(NOT MPI_CXX_FOUND)
    message(FATAL_ERROR "SUHMO_MPI is ON but no MPI was found: install libopenmpi-dev and openmpi-bin (scripts/setup.sh does) "
                        "or configure with -DSUHMO_MPI=OFF (single-process training only)")
  endif()
endif()
if(SUHMO_WITH_ONEDNN)
  # Not find_package(dnnl): Debian's dnnl-config.cmake also demands the OpenCL headers, which
  # the CPU-only use here does not need.
  find_path(DNNL_INCLUDE_DIR dnnl.h)
  find_library(DNNL_LIBRARY dnnl)
  if(NOT DNNL_INCLUDE_DIR OR NOT DNNL_LIBRARY)
    message(FATAL_ERROR "SUHMO_WITH_ONEDNN is ON but oneDNN was not found: install libdnnl-dev (scripts/setup.sh does) "
                        "or configure with -DSUHMO_WITH_ONEDNN=OFF (every product then runs on Eigen, about 1.5x slower)")
  endif()
  add_library(suhmo_dnnl INTERFACE)
  set(SUHMO_DNNL_TARGET suhmo_dnnl)
  target_include_directories(suhmo_dnnl SYSTEM INTERFACE ${DNNL_INCLUDE_DIR})
  target_link_libraries(suhmo_dnnl INTERFACE ${DNNL_LIBRARY})
endif()

add_library(suhmo_build_flags INTERFACE)
target_compile_options(suhmo_build_flags INTERFACE -Wall -Wextra -Wno-unused-parameter)
# Nothing reads errno after a math call; without it std::sqrt in a loop (Adam) can vectorise.
# IEEE results are unchanged (sqrt stays correctly rounded).
target_compile_options(suhmo_build_flags INTERFACE -fno-math-errno)
if(SUHMO_NATIVE)
  target_compile_options(suhmo_build_flags INTERFACE -march=native)
endif()
if(SUHMO_SANITIZE)
  target_compile_options(suhmo_build_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(suhmo_build_flags INTERFACE -fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------------------------------------
# suhmo_common: precision-independent code (atomic file output, file formats, data pipeline,
# metrics, rasteriser)
# ---------------------------------------------------------------------------------------------
file(GLOB SUHMO_COMMON_SOURCES CONFIGURE_DEPENDS io/*.cpp data/*.cpp raster/*.cpp metrics/*.cpp media/*.cpp)
add_library(suhmo_common STATIC ${SUHMO_COMMON_SOURCES})
target_include_directories(suhmo_common PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/suhmo>)
target_include_directories(suhmo_common SYSTEM PRIVATE /usr/include/stb)
target_link_libraries(suhmo_common PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE $<BUILD_INTERFACE:suhmo_build_flags>)
if(SUHMO_NATIVE)
  # Public: Eigen's vectorised types change layout with the instruction set, so code that uses
  # suhmo's headers must be compiled for the same CPU as the library (or crash on a mismatch).
  target_compile_options(suhmo_common PUBLIC -march=native)
endif()

# ---------------------------------------------------------------------------------------------
# The numeric library, built twice from the same sources: float32 (training, benchmarks) and
# float64 (gradient checks, PyTorch parity). Each lives in its own inline namespace
# (suhmo::real_f32 / suhmo::real_f64), so the two can even share one program.
# The objects are kept in an OBJECT library so executables that link it directly keep every
# op's registrar (a static archive would let the linker drop unreferenced op files).
# ---------------------------------------------------------------------------------------------
file(GLOB SUHMO_NUMERIC_SOURCES CONFIGURE_DEPENDS autograd/*.cpp nn/*.cpp models/*.cpp losses/*.cpp)
foreach(prec f32 f64)
  if(prec STREQUAL f32)
    set(real float)
  else()
    set(real double)
  endif()
  add_library(suhmo_${prec}_objects OBJECT ${SUHMO_NUMERIC_SOURCES})
  target_compile_definitions(suhmo_${prec}_objects PUBLIC SUHMO_REAL=${real} SUHMO_REAL_NS=real_${prec})
  target_include_directories(suhmo_${prec}_objects PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/suhmo>)
  target_link_libraries(suhmo_${prec}_objects PUBLIC suhmo_common Eigen3::Eigen OpenMP::OpenMP_CXX
                        PRIVATE $<BUILD_INTERFACE:suhmo_build_flags>)
  add_library(suhmo_${prec} STATIC $<TARGET_OBJECTS:suhmo_${prec}_objects>)
  if(prec STREQUAL f32 AND SUHMO_WITH_ONEDNN)
    # oneDNN's matmul is float32: the float64 build (gradient checks) keeps Eigen for everything.
    target_compile_definitions(suhmo_${prec}_objects PRIVATE SUHMO_HAVE_ONEDNN=1)
    target_link_libraries(suhmo_${prec}_objects PUBLIC suhmo_dnnl)
    target_link_libraries(suhmo_${prec} PUBLIC suhmo_dnnl)
  endif()
  target_compile_definitions(suhmo_${prec} PUBLIC SUHMO_REAL=${real} SUHMO_REAL_NS=real_${prec})
  target_include_directories(suhmo_${prec} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/suhmo>)
  target_link_libraries(suhmo_${prec} PUBLIC suhmo_common Eigen3::Eigen OpenMP::OpenMP_CXX)
  add_library(suhmo::${prec} ALIAS suhmo_${prec})
endforeach()
add_library(suhmo::common ALIAS suhmo_common)

# ---------------------------------------------------------------------------------------------
# Optional media support (dlib face landmarks, FFmpeg decoding, giflib)
# ---------------------------------------------------------------------------------------------
if(SUHMO_WITH_MEDIA AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/media/extract/CMakeLists.txt)
  add_subdirectory(media/extract)
endif()

# ---------------------------------------------------------------------------------------------
# The processes of a training run (dist/, float32): MPI's world, or this process alone
# ---------------------------------------------------------------------------------------------
if(SUHMO_MPI)
  add_library(suhmo_dist OBJECT dist/build_identity.cpp dist/process_group_mpi.cpp)
  target_link_libraries(suhmo_dist PUBLIC MPI::MPI_CXX)
  target_compile_definitions(suhmo_dist PUBLIC SUHMO_HAVE_MPI=1)
else()
  add_library(suhmo_dist OBJECT dist/build_identity.cpp dist/process_group_single.cpp)
endif()
target_link_libraries(suhmo_dist PUBLIC suhmo_f32_objects PRIVATE suhmo_build_flags)

# ---------------------------------------------------------------------------------------------
# The command-line program: build/suhmo (float32)
# ---------------------------------------------------------------------------------------------
file(GLOB SUHMO_APP_SOURCES CONFIGURE_DEPENDS apps/*.cpp)
list(REMOVE_ITEM SUHMO_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/apps/suhmo_bench.cpp)  # suhmo_bench's main (bench/)
add_executable(suhmo ${SUHMO_APP_SOURCES})
target_link_libraries(suhmo PRIVATE suhmo_f32_objects suhmo_dist cxxopts::cxxopts suhmo_build_flags)
# The last place `suhmo train`/`eval` look for the bundled dataset (apps/run_dir.hpp), for a
# binary copied out of its build tree.
target_compile_definitions(suhmo PRIVATE SUHMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(TARGET suhmo_extract)
  target_link_libraries(suhmo PRIVATE suhmo_extract)
endif()

# ---------------------------------------------------------------------------------------------
# Examples, benchmarks, tests
# ---------------------------------------------------------------------------------------------
file(GLOB SUHMO_EXAMPLES CONFIGURE_DEPENDS examples/*.cpp)
foreach(src ${SUHMO_EXAMPLES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(example_${name} ${src})
  target_link_libraries(example_${name} PRIVATE suhmo_f32_objects suhmo_build_flags)
endforeach()

add_subdirectory(bench)

if(SUHMO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---------------------------------------------------------------------------------------------
# Install + find_package(suhmo) config
# ---------------------------------------------------------------------------------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS suhmo_common suhmo_f32 suhmo_f64 ${SUHMO_DNNL_TARGET} EXPORT suhmoTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS suhmo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Found by an installed bin/suhmo as ../share/suhmo/datasets/landmarks (apps/run_dir.hpp).
install(DIRECTORY datasets/landmarks DESTINATION share/suhmo/datasets)
foreach(dir io autograd nn models losses data raster metrics media)
  install(DIRECTORY ${dir}/ DESTINATION include/suhmo/${dir} FILES_MATCHING PATTERN "*.hpp")
endforeach()
install(EXPORT suhmoTargets NAMESPACE suhmo:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/suhmo)
configure_package_config_file(cmake/suhmoConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/suhmoConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/suhmo)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/suhmoConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/suhmoConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/suhmoConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/suhmo)
