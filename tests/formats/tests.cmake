# XDMF views read by meshio and ParaView (77 = a reader is missing and not required)
uhpc_cli_test(cli_views formats/cli_views.sh)
set_tests_properties(cli_views PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
# two identical runs give byte-identical scene, results and XDMF files
uhpc_cli_test(cli_reproducible formats/cli_reproducible.sh)
