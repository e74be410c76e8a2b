# uhpc export: LAMMPS data read by LAMMPS, VTU read by meshio (77 = a reader missing, not required)
uhpc_cli_test(cli_export export/cli_export.sh)
set_tests_properties(cli_export PROPERTIES SKIP_RETURN_CODE 77)
