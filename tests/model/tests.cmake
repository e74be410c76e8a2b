uhpc_unit_test(test_damage_map SOURCES ${CMAKE_SOURCE_DIR}/tests/model/test_damage_map.c LIBS uhpc_model)
uhpc_cli_test(cli_damage_map model/cli_damage_map.sh)
uhpc_unit_test(test_dsm SOURCES ${CMAKE_SOURCE_DIR}/tests/model/test_dsm.c LIBS uhpc_model)
