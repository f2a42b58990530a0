# libFuzzer targets for the three parsers that read untrusted files. A standalone
# project, built with clang (libFuzzer ships with clang, not gcc) by scripts/fuzz.sh:
#
#   CXX=clang++ cmake -S fuzz -B build-fuzz && cmake --build build-fuzz -j2
#
# Every target links only the sources it needs, compiled with ASan + UBSan + libFuzzer's
# coverage instrumentation; the checkpoint target uses the float32 numeric sources (as the
# suhmo binary does) because it also runs the model/train config parsers a checkpoint carries.
cmake_minimum_required(VERSION 3.25)
project(suhmo_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): CXX=clang++ cmake -S fuzz -B build-fuzz")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)  # autograd/gemm.cpp and parallel.hpp call the OpenMP runtime (clang: libomp-dev)

set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

add_library(fuzz_flags INTERFACE)
target_compile_options(fuzz_flags INTERFACE ${SAN} -fsanitize=fuzzer-no-link -Wno-unknown-pragmas)
target_link_options(fuzz_flags INTERFACE ${SAN})
target_include_directories(fuzz_flags INTERFACE ${ROOT})
target_link_libraries(fuzz_flags INTERFACE Eigen3::Eigen)

# Precision-independent file-format code.
add_library(fuzz_data OBJECT ${ROOT}/data/npy.cpp ${ROOT}/data/manifest.cpp ${ROOT}/io/atomic_file.cpp ${ROOT}/io/paths.cpp)
target_link_libraries(fuzz_data PRIVATE fuzz_flags)

# The float32 numeric library (checkpoints and the configs stored in them).
file(GLOB NUMERIC ${ROOT}/autograd/*.cpp ${ROOT}/nn/*.cpp ${ROOT}/models/*.cpp ${ROOT}/losses/*.cpp)
file(GLOB DATA_ALL ${ROOT}/io/*.cpp ${ROOT}/data/*.cpp)
add_library(fuzz_numeric OBJECT ${NUMERIC} ${DATA_ALL})
target_compile_definitions(fuzz_numeric PUBLIC SUHMO_REAL=float SUHMO_REAL_NS=real_f32)
target_link_libraries(fuzz_numeric PRIVATE fuzz_flags OpenMP::OpenMP_CXX)

foreach(t npy manifest)
  add_executable(fuzz_${t} fuzz_${t}.cpp $<TARGET_OBJECTS:fuzz_data>)
  target_link_libraries(fuzz_${t} PRIVATE fuzz_flags)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()

add_executable(fuzz_checkpoint fuzz_checkpoint.cpp $<TARGET_OBJECTS:fuzz_numeric>)
target_compile_definitions(fuzz_checkpoint PRIVATE SUHMO_REAL=float SUHMO_REAL_NS=real_f32)
target_link_libraries(fuzz_checkpoint PRIVATE fuzz_flags OpenMP::OpenMP_CXX)
target_link_options(fuzz_checkpoint PRIVATE -fsanitize=fuzzer)
