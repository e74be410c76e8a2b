# campaign tests: plan/run/status/collect through the CLI on a 54-particle lattice
uhpc_cli_test(cli_campaign campaign/cli_campaign.sh)
set_tests_properties(cli_campaign PROPERTIES TIMEOUT 300)
# a real one-node Slurm (munge + slurmctld + slurmd started by the script); 77 = skipped
uhpc_cli_test(cli_campaign_slurm campaign/cli_campaign_slurm.sh)
set_tests_properties(cli_campaign_slurm PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 RUN_SERIAL ON)
# the campaign library itself (plan, names, manifest, states, collect); also under the sanitizers
uhpc_unit_test(test_campaign SOURCES ${CMAKE_SOURCE_DIR}/tests/campaign/test_campaign.c
               LIBS uhpc_campaign)
