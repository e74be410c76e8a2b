if(TARGET uhpc_solver)
  add_executable(bench_solver ${CMAKE_SOURCE_DIR}/bench/bench_solver.c)
  target_link_libraries(bench_solver PRIVATE uhpc_solver uhpc_core)
endif()
