# uhpc stitch tests (issue 11): pairwise registration, placement, layouts, end-to-end tile sets
foreach(t test_stitch_layout test_stitch_pair test_stitch_solve test_stitch_grid)
  uhpc_unit_test(${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/stitch/${t}.c LIBS uhpc_imaging)
endforeach()
