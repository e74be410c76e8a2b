if(UHPC_HAVE_CUDA)
  add_executable(bench_solver_gpu ${CMAKE_SOURCE_DIR}/bench/bench_solver_gpu.c)
  target_link_libraries(bench_solver_gpu PRIVATE uhpc_solver uhpc_core)
endif()
