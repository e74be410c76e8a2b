# statistics layer: censored S-N regression against R survreg, forward selection blind checks
uhpc_unit_test(test_sn_regression SOURCES ${CMAKE_SOURCE_DIR}/tests/stats/test_sn_regression.c LIBS uhpc_model)
uhpc_unit_test(test_sn_blind SOURCES ${CMAKE_SOURCE_DIR}/tests/stats/test_sn_blind.c ${CMAKE_SOURCE_DIR}/tests/stats/blind_gen.c LIBS uhpc_model)
