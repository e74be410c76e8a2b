# Benchmarks (not part of the test suite): build with the project, run by hand.
if(TARGET uhpc_solver)
  add_executable(bench_solver bench_solver.c)
  target_link_libraries(bench_solver PRIVATE uhpc_solver uhpc_core)
endif()
