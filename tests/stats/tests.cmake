# statistics layer: censored S-N regression against R survreg, forward selection blind checks
uhpc_unit_test(test_sn_regression SOURCES ${CMAKE_SOURCE_DIR}/tests/stats/test_sn_regression.c LIBS uhpc_model)
uhpc_unit_test(test_sn_blind SOURCES ${CMAKE_SOURCE_DIR}/tests/stats/test_sn_blind.c ${CMAKE_SOURCE_DIR}/tests/stats/blind_gen.c LIBS uhpc_model)
add_test(NAME cli_loop_stats COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stats/cli_loop_stats.sh $<TARGET_FILE:uhpc>)
set_tests_properties(cli_loop_stats PROPERTIES LABELS "cli" ENVIRONMENT "UHPC_SOURCE=${CMAKE_SOURCE_DIR}")
# the model-baseline case renders a report (cairo): fontconfig's process-lifetime caches are
# reported by LeakSanitizer under UHPC_SANITIZE
set_property(TEST test_sn_blind APPEND PROPERTY ENVIRONMENT
             "LSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/tests/report/lsan.supp")
