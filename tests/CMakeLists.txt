find_package(Catch2 2.13 REQUIRED)
include(Catch)

# Unit tests run in float64 (gradient checks, PyTorch parity); tests/f32 holds the few that
# need the float32 build (allocation counts of a training step, float32/float64 agreement).
file(GLOB SUHMO_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
add_executable(suhmo_tests ${SUHMO_TEST_SOURCES})
target_link_libraries(suhmo_tests PRIVATE suhmo_f64_objects Catch2::Catch2WithMain suhmo_build_flags)
target_compile_definitions(suhmo_tests PRIVATE
  SUHMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SUHMO_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
  SUHMO_LANDMARKS="${PROJECT_SOURCE_DIR}/datasets/landmarks"
  SUHMO_BINARY="$<TARGET_FILE:suhmo>")
if(TARGET suhmo_extract)
  target_link_libraries(suhmo_tests PRIVATE suhmo_extract)
endif()

file(GLOB SUHMO_TEST_F32_SOURCES CONFIGURE_DEPENDS f32/*.cpp)
set(SUHMO_TEST_EXES suhmo_tests)
if(SUHMO_TEST_F32_SOURCES)
list(APPEND SUHMO_TEST_EXES suhmo_tests_f32)
add_executable(suhmo_tests_f32 ${SUHMO_TEST_F32_SOURCES} ${PROJECT_SOURCE_DIR}/bench/alloc_counter.cpp)
target_link_libraries(suhmo_tests_f32 PRIVATE suhmo_f32_objects Catch2::Catch2WithMain suhmo_build_flags)
target_compile_definitions(suhmo_tests_f32 PRIVATE
  SUHMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SUHMO_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
  SUHMO_LANDMARKS="${PROJECT_SOURCE_DIR}/datasets/landmarks"
  SUHMO_BINARY="$<TARGET_FILE:suhmo>")
add_dependencies(suhmo_tests_f32 suhmo)
endif()
add_dependencies(suhmo_tests suhmo)

# The suite runs with 1 and 2 OpenMP threads; tests tagged [slow] are left to scripts/test.sh --slow.
foreach(threads 1 2)
  foreach(exe ${SUHMO_TEST_EXES})
    add_test(NAME ${exe}_omp${threads} COMMAND ${exe} "~[slow]" --order decl)
    set_tests_properties(${exe}_omp${threads} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=${threads}" TIMEOUT 900)
  endforeach()
endforeach()

# The folders' include layering (scripts/check_layers.sh): no cycle, no dependency upwards.
add_test(NAME check_layers COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_layers.sh ${PROJECT_SOURCE_DIR})

# Data-parallel training (build with SUHMO_MPI): a float32 suite run under mpirun on 2 ranks
# (ctest -L mpi runs it alone), and the CLI's multi-rank behaviour (tests/mpi/train_ranks.sh).
if(SUHMO_MPI)
  find_program(SUHMO_MPIEXEC NAMES mpirun mpiexec HINTS ${MPIEXEC_EXECUTABLE})
  add_executable(suhmo_tests_mpi mpi/test_data_parallel.cpp)
  target_link_libraries(suhmo_tests_mpi PRIVATE suhmo_f32_objects suhmo_dist Catch2::Catch2WithMain suhmo_build_flags)
  add_test(NAME mpi_data_parallel
           COMMAND ${SUHMO_MPIEXEC} --allow-run-as-root --oversubscribe -np 2 $<TARGET_FILE:suhmo_tests_mpi> --order decl)
  add_test(NAME mpi_train_ranks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/train_ranks.sh $<TARGET_FILE:suhmo> ${SUHMO_MPIEXEC})
  set_tests_properties(mpi_data_parallel mpi_train_ranks PROPERTIES LABELS mpi TIMEOUT 600 ENVIRONMENT "OMP_NUM_THREADS=1")
endif()
