if(TARGET uhpc_model)
  add_executable(bench_dsm ${CMAKE_SOURCE_DIR}/bench/bench_dsm.c)
  target_link_libraries(bench_dsm PRIVATE uhpc_model uhpc_core)
endif()
