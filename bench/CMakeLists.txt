# Benchmarks: each module adds bench/<module>.cmake
file(GLOB bench_parts ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(f ${bench_parts})
  include(${f})
endforeach()
