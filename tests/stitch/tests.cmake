# uhpc stitch tests: pairwise registration, placement, layouts, end-to-end tile sets
foreach(t test_stitch_layout test_stitch_pair test_stitch_solve test_stitch_grid)
  uhpc_unit_test(${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/stitch/${t}.c LIBS uhpc_imaging)
endforeach()

# tile-set generator for the CLI test and the benchmark (bench/bench_stitch.sh)
add_executable(stitch_mktiles ${CMAKE_SOURCE_DIR}/tests/stitch/stitch_mktiles.c)
target_include_directories(stitch_mktiles PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(stitch_mktiles PRIVATE uhpc_imaging uhpc_core)
add_test(NAME cli_stitch COMMAND bash ${CMAKE_SOURCE_DIR}/tests/stitch/cli_stitch.sh
         $<TARGET_FILE:uhpc> $<TARGET_FILE:stitch_mktiles>)
set_tests_properties(cli_stitch PROPERTIES LABELS "cli"
  ENVIRONMENT "UHPC_SHARED=${CMAKE_SOURCE_DIR}/../shared;UHPC_SOURCE=${CMAKE_SOURCE_DIR}")
