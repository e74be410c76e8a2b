# uhpc export: LAMMPS data read by LAMMPS, VTU read by meshio (77 = a reader missing, not required)
uhpc_cli_test(cli_export export/cli_export.sh)
set_tests_properties(cli_export PROPERTIES SKIP_RETURN_CODE 77)
# the placed grains as STL, read back with the project's mesh reader (volumes, positions)
uhpc_unit_test(test_grains_export SOURCES ${CMAKE_SOURCE_DIR}/tests/export/test_grains_export.c
               LIBS uhpc_geometry)
# the placed grains as STL and .vtu, read by meshio (77 = meshio missing, not required)
uhpc_cli_test(cli_export_grains export/cli_export_grains.sh)
set_tests_properties(cli_export_grains PROPERTIES SKIP_RETURN_CODE 77)
