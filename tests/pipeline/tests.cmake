uhpc_cli_test(cli_pipeline pipeline/cli_pipeline.sh)
set_tests_properties(cli_pipeline PROPERTIES TIMEOUT 900)
