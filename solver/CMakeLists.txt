# uhpc solver: bonded-particle DEM with the paper's rheological bond law (CPU reference path).
# solver/laws/*.h are host/device headers; the CUDA backend (solver/cuda/*.cu) includes
# them unchanged and replaces gpu_stub.c.
# uhpc_solver is static; with UHPC_SHARED (top-level CMakeLists.txt) also uhpc_solver_shared,
# libuhpc_solver.so, linked against libuhpc_core.so.
foreach(sfx "" ${UHPC_LIB_SUFFIXES})
  set(t uhpc_solver${sfx})
  if(sfx)
    add_library(${t} SHARED)
    uhpc_shared_properties(${t} uhpc_solver)
  else()
    add_library(${t} STATIC)
  endif()
  target_sources(${t} PRIVATE sim.c cpu_loop.c gpu_stub.c bond_registry.c params.c io.c run.c
                              protocol_static.c protocol_fatigue.c)
  target_include_directories(${t} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${t} PUBLIC uhpc_core${sfx} PkgConfig::GSL m)
  if(OpenMP_C_FOUND)
    target_link_libraries(${t} PUBLIC OpenMP::OpenMP_C)
  endif()
endforeach()
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_run.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_solver)

# CUDA backend: the same law headers compiled by nvcc; without CUDA, gpu_stub.c
# refuses --device gpu with a clear message.
if(UHPC_HAVE_CUDA)
  set_source_files_properties(gpu_stub.c PROPERTIES HEADER_FILE_ONLY ON)
  # no fused multiply-add: the GPU then does the CPU path's arithmetic operation for operation
  set_source_files_properties(cuda/gpu_backend.cu PROPERTIES COMPILE_OPTIONS "--fmad=false;-O3")
  foreach(sfx "" ${UHPC_LIB_SUFFIXES})
    target_sources(uhpc_solver${sfx} PRIVATE cuda/gpu_backend.cu)
    target_link_libraries(uhpc_solver${sfx} PUBLIC CUDA::cudart_static)
    target_compile_definitions(uhpc_solver${sfx} PUBLIC UHPC_HAVE_CUDA)
  endforeach()
endif()
