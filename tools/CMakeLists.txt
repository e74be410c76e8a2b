# The uhpc command: thin front end. Each module adds its cmd_*.c through UHPC_TOOL_SOURCES
# and its library through UHPC_TOOL_LIBS (see the module CMakeLists.txt files).
get_property(extra_src GLOBAL PROPERTY UHPC_TOOL_SOURCES)
get_property(extra_libs GLOBAL PROPERTY UHPC_TOOL_LIBS)
add_executable(uhpc uhpc.c cmd_scene.c cmd_export.c ${extra_src})
target_include_directories(uhpc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uhpc PRIVATE ${extra_libs} uhpc_core)
# last resort for data files of the source tree (uhpc loop --model default parameters)
target_compile_definitions(uhpc PRIVATE UHPC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
