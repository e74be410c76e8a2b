# uhpc report tests (unit: statistics, CSV, figures/HTML/JSON; cli: the three subcommands)
uhpc_unit_test(test_report_stats SOURCES ${CMAKE_SOURCE_DIR}/tests/report/test_report_stats.c
               LIBS uhpc_report)
uhpc_unit_test(test_report_csv SOURCES ${CMAKE_SOURCE_DIR}/tests/report/test_report_csv.c
               LIBS uhpc_report)
uhpc_unit_test(test_report_output SOURCES ${CMAKE_SOURCE_DIR}/tests/report/test_report_output.c
               ${CMAKE_SOURCE_DIR}/tests/report/fixture.c LIBS uhpc_report)
target_include_directories(test_report_output PRIVATE ${CMAKE_SOURCE_DIR}/report)

add_executable(report_fixture ${CMAKE_SOURCE_DIR}/tests/report/fixture_main.c
               ${CMAKE_SOURCE_DIR}/tests/report/fixture.c)
target_link_libraries(report_fixture PRIVATE uhpc_core)
add_test(NAME cli_report COMMAND bash ${CMAKE_SOURCE_DIR}/tests/report/test_report_cli.sh
         $<TARGET_FILE:uhpc> $<TARGET_FILE:report_fixture>)
set_tests_properties(cli_report PROPERTIES LABELS "cli"
  ENVIRONMENT "UHPC_SHARED=${CMAKE_SOURCE_DIR}/../shared;UHPC_SOURCE=${CMAKE_SOURCE_DIR}")
# fontconfig's process-lifetime caches are reported by LeakSanitizer under UHPC_SANITIZE
foreach(t test_report_output cli_report)
  set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT
               "LSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/tests/report/lsan.supp")
endforeach()
