# Benchmarks (not part of the test suite): each module adds bench/<module>.cmake; results and the
# commands that produced them are in docs/benchmarks.md.
file(GLOB bench_parts ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(f ${bench_parts})
  include(${f})
endforeach()
