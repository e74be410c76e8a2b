# cmake --install into a fresh prefix; a consumer built with pkg-config and find_package(uhpc)
uhpc_cli_test(cli_install install/cli_install.sh)
set_tests_properties(cli_install PROPERTIES TIMEOUT 120)
