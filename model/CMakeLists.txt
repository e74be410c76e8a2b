add_library(uhpc_model STATIC damage_map.c specimen.c dsm.c)
target_link_libraries(uhpc_model PUBLIC uhpc_core PkgConfig::GSL)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_damage_map.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_model)
