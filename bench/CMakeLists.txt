# Benchmarks (not part of the test suite): build with the project, run by hand; results and the
# commands that produced them are in docs/benchmarks.md.
if(TARGET uhpc_solver)
  add_executable(bench_solver bench_solver.c)
  target_link_libraries(bench_solver PRIVATE uhpc_solver uhpc_core)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/gpu.cmake)
if(TARGET uhpc_imaging)
  add_executable(bench_stitch bench_stitch.c)
  target_link_libraries(bench_stitch PRIVATE uhpc_imaging uhpc_core)
endif()
