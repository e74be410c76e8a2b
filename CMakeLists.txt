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
find_library(CMOCKA_LIB cmocka)
find_path(CMOCKA_INCLUDE cmocka.h)

execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE UHPC_GIT_REV OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT UHPC_GIT_REV)
  set(UHPC_GIT_REV unknown)
endif()

# ---- core library: errors, files, config, HDF5 scene ----
add_library(uhpc_core STATIC core/error.c core/fileio.c core/progress.c core/config.c
                             core/h5util.c core/scene.c core/scene_lattice.c
                             core/xdmf.c core/export.c)
target_include_directories(uhpc_core PUBLIC ${CMAKE_SOURCE_DIR}/include ${HDF5_INCLUDE_DIRS})
target_compile_definitions(uhpc_core PRIVATE UHPC_VERSION="${PROJECT_VERSION}"
                                             UHPC_GIT_REV="${UHPC_GIT_REV}"
                                             $<$<BOOL:${UHPC_HAVE_CUDA}>:UHPC_HAVE_CUDA>)
target_link_libraries(uhpc_core PUBLIC PkgConfig::JANSSON ${HDF5_C_LIBRARIES} OpenSSL::Crypto m)

foreach(mod imaging geometry solver report model pipeline campaign)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
  endif()
endforeach()
add_subdirectory(tools)

# ---- install: the uhpc command, the core and solver libraries (static), the public headers,
# uhpc.pc and a CMake package (find_package(uhpc): uhpc::core, uhpc::solver, uhpc::uhpc) ----
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS uhpc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS uhpc_core uhpc_solver ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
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
# the prefix is known only at install time (cmake --install --prefix P)
install(CODE "set(PROJECT_VERSION \"${PROJECT_VERSION}\")
  set(CMAKE_INSTALL_LIBDIR \"${CMAKE_INSTALL_LIBDIR}\")
  set(CMAKE_INSTALL_INCLUDEDIR \"${CMAKE_INSTALL_INCLUDEDIR}\")
  set(UHPC_PC_OPENMP \"${UHPC_PC_OPENMP}\")
  set(UHPC_PC_CUDA \"${UHPC_PC_CUDA}\")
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
