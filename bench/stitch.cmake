if(TARGET uhpc_imaging)
  add_executable(bench_stitch ${CMAKE_SOURCE_DIR}/bench/bench_stitch.c)
  target_link_libraries(bench_stitch PRIVATE uhpc_imaging uhpc_core)
endif()
