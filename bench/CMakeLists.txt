# The benchmark (docs/performance.md): the PyTorch peer's model built on the engine, compiled in
# both precisions, and `suhmo_bench`, an executable that adds a counting allocator and the
# float32/float64 check to the `suhmo bench` command. The CLI gets the float32 model only.
foreach(prec f32 f64)
  add_library(suhmo_bench_model_${prec} OBJECT peer_gan.cpp)
  target_link_libraries(suhmo_bench_model_${prec} PUBLIC suhmo_${prec}_objects PRIVATE suhmo_build_flags)
endforeach()
target_link_libraries(suhmo PRIVATE suhmo_bench_model_f32)

# The float64 objects come in as plain objects, without their usage requirements: the bench's own
# sources are compiled for float32 (SUHMO_REAL=float) only.
add_executable(suhmo_bench ${PROJECT_SOURCE_DIR}/apps/suhmo_bench.cpp ${PROJECT_SOURCE_DIR}/apps/command.cpp
               ${PROJECT_SOURCE_DIR}/apps/cmd_bench.cpp alloc_counter.cpp alloc_hooks.cpp precision_check.cpp
               $<TARGET_OBJECTS:suhmo_f64_objects> $<TARGET_OBJECTS:suhmo_bench_model_f64>)
target_link_libraries(suhmo_bench PRIVATE suhmo_bench_model_f32 suhmo_f32_objects suhmo_dist cxxopts::cxxopts suhmo_build_flags)
# The allocation tracer prints source paths relative to the repository.
target_compile_definitions(suhmo_bench PRIVATE SUHMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
