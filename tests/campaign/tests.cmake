# campaign tests: plan/run/status/collect through the CLI on a 54-particle lattice
uhpc_cli_test(cli_campaign campaign/cli_campaign.sh)
set_tests_properties(cli_campaign PROPERTIES TIMEOUT 300)
