# uhpc campaign: many runs from one campaign file (plan, local runner, Slurm array, collect).
add_library(uhpc_campaign STATIC plan.c task.c collect.c slurm.c)
target_include_directories(uhpc_campaign PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uhpc_campaign PUBLIC uhpc_solver uhpc_core)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_campaign.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_campaign)
