# imaging module tests (uhpc segment)
foreach(t test_nlm test_bandpass test_kmeans test_particles test_io test_segment)
  uhpc_unit_test(${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/imaging/${t}.c LIBS uhpc_imaging)
endforeach()
