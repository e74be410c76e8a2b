cmake_minimum_required(VERSION 3.20)
project(uhpc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(UHPC_CUDA AUTO CACHE STRING "Build the CUDA path: AUTO (when nvcc is found), ON, OFF")
set_property(CACHE UHPC_CUDA PROPERTY STRINGS AUTO ON OFF)
option(UHPC_SANITIZE "Build with -fsanitize=address,undefined" OFF)

# snprintf truncation into fixed path buffers is deliberate and checked where it matters
add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-Wall> $<$<COMPILE_LANGUAGE:C,CXX>:-Wextra>
                    $<$<COMPILE_LANGUAGE:C>:-Wno-missing-field-initializers>
                    $<$<COMPILE_LANGUAGE:C,CXX>:-Wno-format-truncation>)
add_compile_definitions(_GNU_SOURCE)
if(UHPC_SANITIZE)
  add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-fsanitize=address,undefined>
                      $<$<COMPILE_LANGUAGE:C,CXX>:-fno-omit-frame-pointer>
                      $<$<COMPILE_LANGUAGE:C,CXX>:-fno-sanitize-recover=undefined>)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- CUDA (optional) ----
set(UHPC_HAVE_CUDA OFF)
if(NOT UHPC_CUDA STREQUAL "OFF")
  if(NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)
    endif()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(UHPC_HAVE_CUDA ON)
  elseif(UHPC_CUDA STREQUAL "ON")
    message(FATAL_ERROR "UHPC_CUDA=ON but no CUDA compiler (nvcc) was found")
  endif()
endif()
message(STATUS "uhpc: CUDA path ${UHPC_HAVE_CUDA}")

# ---- dependencies (Debian packages in scripts/deps-debian.txt) ----
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
pkg_check_modules(CAIRO IMPORTED_TARGET cairo)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenSSL REQUIRED)
find_package(TIFF REQUIRED)
find_package(PNG REQUIRED)
find_package(OpenMP)
find_package(ZLIB REQUIRED) # core/h5util.c inflates HDF5 chunks in parallel
find_library(CMOCKA_LIB cmocka)
find_path(CMOCKA_INCLUDE cmocka.h)

# The git revision is taken when the build runs (cmake/uhpc_gitrev.cmake), so a build tree
# configured at one commit and rebuilt at another reports the second. -DUHPC_GIT_REV=... fixes
# it instead (a source tarball without .git).
set(UHPC_GIT_REV "" CACHE STRING "Revision compiled into uhpc --version (empty: git describe at build time)")
set(UHPC_GITREV_H ${CMAKE_BINARY_DIR}/generated/uhpc_gitrev.h)
add_custom_target(uhpc_gitrev
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${UHPC_GITREV_H} -DREV=${UHPC_GIT_REV}
          -P ${CMAKE_SOURCE_DIR}/cmake/uhpc_gitrev.cmake
  BYPRODUCTS ${UHPC_GITREV_H}
  COMMENT "uhpc: git revision" VERBATIM)

# ---- core library: errors, files, config, HDF5 scene ----
# Static always (the uhpc command links it); with UHPC_SHARED also libuhpc_core.so from the same
# sources, compiled a second time as position-independent code so the static path stays as fast.
# (off by default in a sanitizer build: its tests link the static libraries only)
set(_uhpc_shared_default ON)
if(UHPC_SANITIZE)
  set(_uhpc_shared_default OFF)
endif()
option(UHPC_SHARED "Also build and install the core and solver libraries as shared libraries"
       ${_uhpc_shared_default})
set(UHPC_LIB_SUFFIXES "")
if(UHPC_SHARED)
  list(APPEND UHPC_LIB_SUFFIXES _shared)
endif()
# SONAME: libuhpc_X.so.MAJOR, or .so.0.MINOR before 1.0 (the ABI may change with each minor
# version then, as the CMake package's SameMinorVersion compatibility says)
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(UHPC_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(UHPC_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()
function(uhpc_shared_properties target base)
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${base} VERSION ${PROJECT_VERSION}
                        SOVERSION ${UHPC_SOVERSION} INSTALL_RPATH "$ORIGIN")
endfunction()
foreach(sfx "" ${UHPC_LIB_SUFFIXES})
  set(t uhpc_core${sfx})
  if(sfx)
    add_library(${t} SHARED)
    uhpc_shared_properties(${t} uhpc_core)
  else()
    add_library(${t} STATIC)
  endif()
  target_sources(${t} PRIVATE core/error.c core/fileio.c core/progress.c core/config.c
                              core/h5util.c core/scene.c core/scene_lattice.c core/xdmf.c
                              core/export.c)
  add_dependencies(${t} uhpc_gitrev)
  target_include_directories(${t} PUBLIC ${CMAKE_SOURCE_DIR}/include ${HDF5_INCLUDE_DIRS}
                                  PRIVATE ${CMAKE_BINARY_DIR}/generated)
  target_compile_definitions(${t} PRIVATE UHPC_VERSION="${PROJECT_VERSION}"
                                          UHPC_HAVE_GITREV_H
                                          $<$<BOOL:${UHPC_HAVE_CUDA}>:UHPC_HAVE_CUDA>)
  target_link_libraries(${t} PUBLIC PkgConfig::JANSSON ${HDF5_C_LIBRARIES} OpenSSL::Crypto
                                   ZLIB::ZLIB m)
  # the scene checks (core/scene.c) and the chunk inflation of large reads (core/h5util.c)
  if(OpenMP_C_FOUND)
    target_link_libraries(${t} PUBLIC OpenMP::OpenMP_C)
  endif()
endforeach()

foreach(mod imaging geometry solver report model pipeline campaign)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
  endif()
endforeach()
add_subdirectory(tools)

# ---- install: the uhpc command, the core and solver libraries (static, and shared with
# UHPC_SHARED), the public headers, uhpc.pc and a CMake package (find_package(uhpc):
# uhpc::core, uhpc::solver, uhpc::core_static, uhpc::solver_static, uhpc::uhpc) ----
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS uhpc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS uhpc_core uhpc_solver ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
if(UHPC_SHARED)
  install(TARGETS uhpc_core_shared uhpc_solver_shared LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
install(FILES include/uhpc/core.h include/uhpc/config.h include/uhpc/scene.h include/uhpc/h5util.h
              include/uhpc/xdmf.h include/uhpc/export.h include/uhpc/solver.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/uhpc)
set(UHPC_PC_OPENMP "")
if(OpenMP_C_FOUND)
  set(UHPC_PC_OPENMP "${OpenMP_C_FLAGS}")
endif()
if(NOT OpenMP_C_FOUND)
  set(OpenMP_C_FOUND 0)
endif()
# a CUDA build's solver library holds the GPU backend: consumers link the CUDA runtime too
set(UHPC_PC_CUDA "")
set(UHPC_CONFIG_CUDA 0)
if(UHPC_HAVE_CUDA)
  set(UHPC_PC_CUDA "-L${CUDAToolkit_LIBRARY_DIR} -lcudart_static -ldl -lrt -lpthread -lstdc++")
  set(UHPC_CONFIG_CUDA 1)
endif()
# uhpc.pc: with the shared libraries installed a consumer links only them (they name their own
# dependencies), the rest is for `pkg-config --static`; without, every link needs the rest.
if(UHPC_SHARED)
  set(UHPC_PC_REQUIRES "Requires.private")
  set(UHPC_PC_LIBS_PRIVATE "Libs.private: ${UHPC_PC_OPENMP} ${UHPC_PC_CUDA} -lm")
  set(UHPC_PC_LIBS "")
  set(UHPC_CONFIG_SHARED 1)
else()
  set(UHPC_PC_REQUIRES "Requires")
  set(UHPC_PC_LIBS_PRIVATE "")
  set(UHPC_PC_LIBS "${UHPC_PC_OPENMP} ${UHPC_PC_CUDA} -lm")
  set(UHPC_CONFIG_SHARED 0)
endif()
# the prefix is known only at install time (cmake --install --prefix P)
install(CODE "set(PROJECT_VERSION \"${PROJECT_VERSION}\")
  set(CMAKE_INSTALL_LIBDIR \"${CMAKE_INSTALL_LIBDIR}\")
  set(CMAKE_INSTALL_INCLUDEDIR \"${CMAKE_INSTALL_INCLUDEDIR}\")
  set(UHPC_PC_REQUIRES \"${UHPC_PC_REQUIRES}\")
  set(UHPC_PC_LIBS \"${UHPC_PC_LIBS}\")
  set(UHPC_PC_LIBS_PRIVATE \"${UHPC_PC_LIBS_PRIVATE}\")
  configure_file(\"${CMAKE_SOURCE_DIR}/cmake/uhpc.pc.in\"
    \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/pkgconfig/uhpc.pc\" @ONLY)")
configure_file(cmake/uhpcConfig.cmake.in ${CMAKE_BINARY_DIR}/uhpcConfig.cmake @ONLY)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/uhpcConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/uhpcConfig.cmake ${CMAKE_BINARY_DIR}/uhpcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/uhpc)

enable_testing()
add_subdirectory(tests)
if(EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
