add_library(uhpc_pipeline STATIC pipeline.c stage.c)
target_link_libraries(uhpc_pipeline PUBLIC uhpc_report uhpc_core)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_pipeline.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_pipeline)
