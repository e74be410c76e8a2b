# imaging module tests (uhpc segment)
foreach(t test_nlm test_bandpass test_kmeans test_particles test_io test_segment)
  uhpc_unit_test(${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/imaging/${t}.c LIBS uhpc_imaging)
endforeach()
uhpc_cli_test(cli_segment cli/test_segment.sh)
# fontconfig's process-lifetime caches are not leaks of ours (ASan/LSan builds)
set_property(TEST test_segment cli_segment APPEND PROPERTY ENVIRONMENT
             "LSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/tests/imaging/lsan.supp")

# image input: JPEG, pages, SEM pixel-size tags, dpi, tiny and truncated files (CLI)
add_executable(image_fixtures ${CMAKE_SOURCE_DIR}/tests/imaging/image_fixtures.c)
target_include_directories(image_fixtures PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(image_fixtures PRIVATE uhpc_imaging uhpc_core)
add_test(NAME cli_image_input COMMAND bash ${CMAKE_SOURCE_DIR}/tests/imaging/cli_image_input.sh
         $<TARGET_FILE:uhpc> $<TARGET_FILE:image_fixtures>)
set_tests_properties(cli_image_input PROPERTIES LABELS "cli")

# the accuracy target at 8000 x 8000 px, 8- and 16-bit (~1.5 GiB, minutes on 2 cores): label long
uhpc_unit_test(test_segment_8000 SOURCES ${CMAKE_SOURCE_DIR}/tests/imaging/test_segment_8000.c
               LIBS uhpc_imaging LABELS long)
