# imaging module tests (uhpc segment)
foreach(t test_nlm)
  uhpc_unit_test(${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/imaging/${t}.c LIBS uhpc_imaging)
endforeach()
