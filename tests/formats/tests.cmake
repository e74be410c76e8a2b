# XDMF views read by meshio and ParaView (77 = a reader is missing and not required)
uhpc_cli_test(cli_views formats/cli_views.sh)
set_tests_properties(cli_views PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
