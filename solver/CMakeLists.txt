# uhpc solver: bonded-particle DEM with the paper's rheological bond law (CPU reference path).
# solver/laws/*.h are host/device headers; the CUDA backend (solver/gpu_*.cu, issue 6) includes
# them unchanged and replaces gpu_stub.c.
add_library(uhpc_solver STATIC sim.c cpu_loop.c gpu_stub.c bond_registry.c params.c io.c run.c
                               protocol_static.c protocol_fatigue.c)
target_include_directories(uhpc_solver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uhpc_solver PUBLIC uhpc_core PkgConfig::GSL m)
if(OpenMP_C_FOUND)
  target_link_libraries(uhpc_solver PUBLIC OpenMP::OpenMP_C)
endif()
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_run.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_solver)
