# uhpc geometry: grain meshes (CGAL), grain placement, dense sphere packing, bonds, binder field.
# CGAL (header-only, Debian libcgal-dev) is confined to cgal_mesh.cpp, compiled as its own object
# library so that CGAL's compile flags (-frounding-math) do not reach the C sources.
find_package(CGAL REQUIRED)
add_library(uhpc_geometry_cgal OBJECT cgal_mesh.cpp)
target_include_directories(uhpc_geometry_cgal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                      ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(uhpc_geometry_cgal PRIVATE CGAL::CGAL)
# CGAL's interval arithmetic checks the FPU rounding mode at start-up; valgrind does not emulate
# it, so the check is disabled (it guards against a mis-configured FPU, not against our inputs).
target_compile_definitions(uhpc_geometry_cgal PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK)
set_target_properties(uhpc_geometry_cgal PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(uhpc_geometry STATIC mesh.c grains.c packing.c bonds.c clinker.c pack.c
                                 $<TARGET_OBJECTS:uhpc_geometry_cgal>)
target_include_directories(uhpc_geometry PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uhpc_geometry PUBLIC uhpc_core PkgConfig::GSL PkgConfig::FFTW3 TIFF::TIFF
                                            PkgConfig::JANSSON CGAL::CGAL m)
if(OpenMP_C_FOUND)
  target_link_libraries(uhpc_geometry PUBLIC OpenMP::OpenMP_C)
endif()
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_pack.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_geometry)
