# uhpc model: links between measurements and model parameters (damage-map, calibrate, loop).
# Runs the solver (uhpc_run) for every objective evaluation and response design point, and uses
# the report module's CSV reader, statistics and plotting layer.
add_library(uhpc_model STATIC damage_map.c specimen.c dsm.c runner.c calibrate.c damage_fit.c packfile.c effects.c loop.c loop_out.c sn_regression.c sn_select.c loop_stats.c)
target_link_libraries(uhpc_model PUBLIC uhpc_core uhpc_solver uhpc_report PkgConfig::GSL PkgConfig::JANSSON)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_damage_map.c
                                                      ${CMAKE_SOURCE_DIR}/tools/cmd_calibrate.c
                                                      ${CMAKE_SOURCE_DIR}/tools/cmd_loop.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_report)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_model)
