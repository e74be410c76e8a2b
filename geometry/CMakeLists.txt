# uhpc geometry: grain meshes (CGAL), grain placement, dense sphere packing, bonds, binder field.
# CGAL (header-only, Debian libcgal-dev) is confined to cgal_mesh.cpp, compiled as its own object
# library so that CGAL's compile flags (-frounding-math) do not reach the C sources.
# we optimise cgal_mesh.cpp in every build type (below), so CGAL's Debug notice does not apply
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL REQUIRED)
add_library(uhpc_geometry_cgal OBJECT cgal_mesh.cpp)
target_include_directories(uhpc_geometry_cgal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                      ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(uhpc_geometry_cgal PRIVATE CGAL::CGAL)
# CGAL's interval arithmetic checks the FPU rounding mode at start-up; valgrind does not emulate
# it, so the check is disabled (it guards against a mis-configured FPU, not against our inputs).
target_compile_definitions(uhpc_geometry_cgal PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK)
# CGAL's own debug assertions and unoptimised templates make Debug/sanitizer builds of this one
# file 10-50x slower; they check CGAL, not uhpc, so they are off and the file is always optimised
# (ASan/UBSan instrumentation stays on).
# GCC 12 at -O2 with ASan reports a -Wmaybe-uninitialized false positive inside CGAL's
# Epic_converter.h (a std::pair of a default-constructed Plane_3); it is CGAL's code, silenced for
# this translation unit only.
target_compile_definitions(uhpc_geometry_cgal PRIVATE CGAL_NDEBUG)
target_compile_options(uhpc_geometry_cgal PRIVATE $<$<CONFIG:Debug>:-O2> -Wno-maybe-uninitialized)
set_target_properties(uhpc_geometry_cgal PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(uhpc_geometry STATIC mesh.c grains.c grains_h5.c grains_export.c packing.c bonds.c
                                 clinker.c pack.c
                                 $<TARGET_OBJECTS:uhpc_geometry_cgal>)
target_include_directories(uhpc_geometry PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uhpc_geometry PUBLIC uhpc_core PkgConfig::GSL PkgConfig::FFTW3 TIFF::TIFF
                                            PkgConfig::JANSSON CGAL::CGAL m)
if(OpenMP_C_FOUND)
  target_link_libraries(uhpc_geometry PUBLIC OpenMP::OpenMP_C)
endif()
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_pack.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_geometry)
