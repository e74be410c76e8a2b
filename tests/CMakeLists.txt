# Tests: cmocka unit tests (label "unit"), CLI tests (label "cli"), long validation runs
# (label "long", excluded from the default suite; run with scripts/test.sh --long).
if(NOT CMOCKA_LIB)
  message(FATAL_ERROR "cmocka not found (Debian package libcmocka-dev)")
endif()

function(uhpc_unit_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${CMOCKA_INCLUDE} ${CMAKE_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${T_LIBS} uhpc_core ${CMOCKA_LIB})
  add_test(NAME ${name} COMMAND ${name})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}"
    ENVIRONMENT "UHPC_SHARED=${CMAKE_SOURCE_DIR}/../shared;UHPC_SOURCE=${CMAKE_SOURCE_DIR};UHPC_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp")
endfunction()

function(uhpc_cli_test name script)
  add_test(NAME ${name} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${script} $<TARGET_FILE:uhpc>)
  set_tests_properties(${name} PROPERTIES LABELS "cli"
    ENVIRONMENT "UHPC_SHARED=${CMAKE_SOURCE_DIR}/../shared;UHPC_SOURCE=${CMAKE_SOURCE_DIR}")
endfunction()

file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
uhpc_unit_test(test_core SOURCES test_core.c)
uhpc_cli_test(cli_foundation cli/test_foundation.sh)
uhpc_cli_test(cli_segment_tiles cli/test_segment_tiles.sh)
uhpc_cli_test(cli_skipped_summary cli/test_skipped_summary.sh)
uhpc_cli_test(cli_pack_progress cli/test_pack_progress.sh)
uhpc_cli_test(cli_help_options cli/test_help_options.sh)

# module tests register themselves here
file(GLOB module_tests ${CMAKE_CURRENT_SOURCE_DIR}/*/tests.cmake)
foreach(f ${module_tests})
  include(${f})
endforeach()

# hostile input files (HDF5 written with the HDF5 API, JSON, options)
uhpc_unit_test(test_hostile_scene SOURCES hostile/test_hostile_scene.c)
uhpc_unit_test(test_hostile_checkpoint SOURCES hostile/test_hostile_checkpoint.c LIBS uhpc_solver)
uhpc_unit_test(test_hostile_results SOURCES hostile/test_hostile_results.c report/fixture.c
               LIBS uhpc_report)
uhpc_unit_test(test_cfg_tables SOURCES hostile/test_cfg_tables.c
               LIBS uhpc_model uhpc_pipeline uhpc_solver)
uhpc_unit_test(test_run_files SOURCES hostile/test_run_files.c LIBS uhpc_solver)
uhpc_cli_test(cli_disk_full hostile/cli_disk_full.sh)
uhpc_cli_test(cli_numeric_options hostile/cli_numeric_options.sh)
uhpc_cli_test(cli_hostile_images hostile/cli_hostile_images.sh)
uhpc_cli_test(cli_hostile_meshes hostile/cli_hostile_meshes.sh)

# CLI tests of bad options and hostile files, also run against the sanitizer build by .ci/run
# (stage 2b: `ctest -L sanitize` in build-asan); tests that pack, simulate or fill a disk are
# left out, being far slower there (cli_pack took 296 s, cli_run and cli_disk_full over 4 min)
set_property(TEST cli_foundation cli_help_options cli_damage_map cli_numeric_options cli_hostile_images
             cli_hostile_meshes APPEND PROPERTY LABELS sanitize)
