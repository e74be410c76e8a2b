# imaging module tests (uhpc segment)
foreach(t test_nlm test_bandpass test_kmeans test_particles test_io test_segment)
  uhpc_unit_test(${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/imaging/${t}.c LIBS uhpc_imaging)
endforeach()
uhpc_cli_test(cli_segment cli/test_segment.sh)
# fontconfig's process-lifetime caches are not leaks of ours (ASan/LSan builds)
set_property(TEST test_segment cli_segment APPEND PROPERTY ENVIRONMENT
             "LSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/tests/imaging/lsan.supp")
